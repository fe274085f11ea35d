/*
 * mdlc_solver.h - the integrator interface: an ops table per method and one
 * solver struct holding the state being integrated.
 *
 * Usage:
 *   mdlc_solver s;
 *   mdlc_solver_init(&s, mdlc_solver_find("dopri5"), model, p, x, v, t0, h, tol);
 *   mdlc_solver_advance(&s, t1);   // s.t == t1 exactly, x holds x(t1)
 *   mdlc_solver_free(&s);
 *
 * Return codes of mdlc_solver_init / mdlc_solver_advance:
 *   MDLC_OK     done; s.t is the requested time
 *   MDLC_ERROR  failure, already reported with mdlc_report(MDLC_ERROR, ...):
 *               the model failed at an accepted point, a derivative is not
 *               finite there, the step size fell below 1e-14*max(1,|t|)
 *               (after DISCARD / non-finite trial stages), more than
 *               max_steps steps in one advance, or out of memory.
 *               x and s.t are left at the last accepted point.
 */
#ifndef MDLC_SOLVER_H
#define MDLC_SOLVER_H

#include <stddef.h>

#include "mdlc_model.h"

typedef struct mdlc_solver mdlc_solver;

typedef struct {
    const char *name;
    int fixed_step; /* 1: s->h is the user's step (--step) */
    int (*init)(mdlc_solver *s);                 /* allocate work; x, t are set */
    int (*advance)(mdlc_solver *s, double tout); /* integrate from s->t to exactly tout */
    void (*free)(mdlc_solver *s);
} mdlc_solver_ops;

struct mdlc_solver {
    const mdlc_solver_ops *ops;
    const mdlc_model *model;
    const double *p; /* n_params */
    double *x;       /* n_states: the state at t (the caller's array) */
    double *v;       /* n_vars: model work space (the caller's array) */
    double t;
    double h;        /* fixed step, or the next adaptive step (0 at init: automatic) */
    double tol;      /* relative and absolute tolerance of adaptive methods */
    long max_steps;  /* per advance() call */
    long n_steps, n_rejected;
    void *work;      /* the method's own data */

    /* ---- counters (every method; `--stats`) and options of implicit methods */
    long n_fevals;       /* model evaluations through mdlc_solver_eval */
    long n_jevals;       /* Jacobian evaluations (analytic, or one finite-difference sweep) */
    long n_newton;       /* Newton iterations on the implicit stage equations */
    long n_newton_fails; /* Newton convergence failures (the step is retried) */
    long n_lu;           /* LU factorizations of the iteration matrix */
    /* implicit methods step past tout and interpolate unless this is set;
     * then they land on tout exactly (use it when inputs change at tout, or
     * the model is not defined beyond it) */
    int exact_tout;
    /* auto: the method in use ("dopri5", then "bdf" once stiffness was
     * detected) and the time of the switch (NAN when none) */
    const char *current_method;
    double switch_time;
    /* the end of the run when the caller knows it (set after init; 0: not
     * known): auto starts with bdf when the model is stiff over the run from
     * the start (auto.c). start_checked: 0 that check is still to be made,
     * 1 made, 2 made and bdf chosen (restarts keep it) */
    double t_end;
    int start_checked;
    /* advance returns after every accepted step (s->t <= tout; with
     * exact_tout no method steps past tout): the event search (events.c)
     * checks the zero crossings step by step */
    int one_step;
    /* after advance: f(s->t, s->x) when the method's last model evaluation
     * was at exactly that point (v is then as mdlc_solver_eval left it
     * there: the event search needs no evaluation of its own), else NULL */
    const double *f_end;
};

/* What --stats prints; see mdlc_solver_get_stats. */
typedef struct {
    long steps, rejected, fevals, jevals, newton, newton_fails, lu;
    const char *method;
    double switch_time; /* auto: when it switched to bdf; NAN when it did not */
    int switch_at_start; /* auto: bdf from the start (the model was stiff there) */
    double cpu_time;    /* mdlc_sim_run: CPU seconds in initialization and integration,
                           output excluded (0 from mdlc_solver_get_stats) */
    /* mdlc_sim_run: events handled (0 from mdlc_solver_get_stats); an event
     * that is both counts in both */
    long state_events, time_events, step_events;
} mdlc_solver_stats;

extern const mdlc_solver_ops mdlc_rk4_ops;
extern const mdlc_solver_ops mdlc_dopri5_ops;
/* Variable-order (1-5), variable-step BDF with a Newton iteration on the
 * analytic (or finite-difference) Jacobian, dense or banded LU (bdf.c). */
extern const mdlc_solver_ops mdlc_bdf_ops;
/* dopri5 with stiffness detection, switching to bdf when the problem is stiff. */
extern const mdlc_solver_ops mdlc_auto_ops;

/* The method called `name` ("auto", "bdf", "dopri5", "rk4"), or NULL. */
const mdlc_solver_ops *mdlc_solver_find(const char *name);
/* Comma-separated method names, for help texts. */
const char *mdlc_solver_names(void);

int mdlc_solver_init(mdlc_solver *s, const mdlc_solver_ops *ops, const mdlc_model *model,
                     const double *p, double *x, double *v, double t0, double h, double tol);
int mdlc_solver_advance(mdlc_solver *s, double tout);
void mdlc_solver_free(mdlc_solver *s);
/* Start the method afresh at (t, s->x) after an event (free + init: no
 * history across the discontinuity, the first step chosen anew; fixed-step
 * methods keep their step). Counters, options and auto's current method are
 * kept, so --stats totals span the restarts. MDLC_OK or MDLC_ERROR. */
int mdlc_solver_restart(mdlc_solver *s, double t);
/* Copy the counters (valid also after a failed advance). */
void mdlc_solver_get_stats(const mdlc_solver *s, mdlc_solver_stats *out);

/* For the methods: dx = f(t, x) through model->derivatives (else evaluate;
 * so v need not be consistent with (t, x) afterwards). Returns MDLC_OK;
 * MDLC_DISCARD when the model discarded or a derivative is not finite (the
 * reason is the last message); MDLC_ERROR when the model failed. */
int mdlc_solver_eval(mdlc_solver *s, double t, const double *x, double *dx);
/* Report "<fmt, ...> at t=<t>" as an error, quoting a pending DISCARD
 * message ("; last model message: ..."); returns MDLC_ERROR. */
int mdlc_solver_fail(double t, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/* The smallest step allowed at time t. */
double mdlc_solver_hmin(double t);
/* 1 when none of a[0..n) is inf or NaN, else 0 (a fast scan for large arrays). */
int mdlc_all_finite(const double *a, size_t n);

#endif
