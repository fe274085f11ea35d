/*
 * mdlc_sim.h - the simulation loop: bind parameters, initialize, then
 * integrate from output time to output time, writing one CSV row at each.
 *
 * Output times are t0 + k*interval for k = 0..N-1 and exactly stop_time
 * last (N = ceil((stop - t0)/interval), with a 1e-9 slack so that rounding
 * does not add a sliver interval).
 *
 * The solver lands exactly on the stop time (exact_tout on the last
 * interval); before that, implicit methods may step past an output time and
 * interpolate. A row with a non-finite value is never written: the run
 * fails naming the variable.
 *
 * mdlc_sim_run returns MDLC_OK, or MDLC_ERROR when binding, initialization,
 * a solver or the output failed (the reason has been reported; the CSV keeps
 * every row written before).
 */
#ifndef MDLC_SIM_H
#define MDLC_SIM_H

#include "mdlc_csv.h"
#include "mdlc_model.h"
#include "mdlc_solver.h"

typedef struct {
    double start_time, stop_time, interval, tolerance;
    double step; /* step of fixed-step solvers; 0: the interval */
    const mdlc_solver_ops *solver;
    int quiet;   /* no progress line (it is only shown on a terminal anyway) */
    mdlc_solver_stats *stats; /* when not NULL: receives the solver's counters (also on failure) */
} mdlc_sim_options;

/* The model's experiment defaults, solver auto, step 0, quiet 0, no stats. */
void mdlc_sim_default_options(const mdlc_model *model, mdlc_sim_options *o);
/* MDLC_OK, or MDLC_ERROR (reported) when the options cannot make a run: a
 * non-finite number, interval <= 0, stop before start, a tolerance outside
 * (0, 1), more than 2^53 output intervals, or an interval below the
 * resolution of the time values. mdlc_sim_run checks them first. */
int mdlc_sim_check_options(const mdlc_sim_options *o);
/* Number of output rows for the options (at least 1; -1 when there are too
 * many to count, which mdlc_sim_check_options refuses). */
long mdlc_sim_output_count(const mdlc_sim_options *o);
/* Time of output row k (0 <= k < mdlc_sim_output_count(o)). */
double mdlc_sim_output_time(const mdlc_sim_options *o, long k);
/* Simulate with parameter values p (n_params; COMPUTED entries are
 * recomputed in place) writing rows to out (NULL: no output). */
int mdlc_sim_run(const mdlc_model *model, const mdlc_sim_options *o, double *p, mdlc_csv *out);

#endif
