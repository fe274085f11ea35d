/*
 * implicit.h - what the implicit integrators share (runtime-internal): the
 * state Jacobian from the best source the model offers, in the storage of an
 * mdlc_linsys, and the weighted norms.
 *
 * Sources, in order of preference:
 *   analytic sparse  model->jacobian_sparse with the model's pattern
 *   analytic dense   model->jacobian (gathered into the pattern if there is one)
 *   colored FD       the pattern, columns with disjoint rows perturbed together
 *   dense FD         one model evaluation per state
 * Finite differences: increment sqrt(eps)*max(|x_j|, scale_j) (scale = the
 * state nominal), forward differences from the f(t, x) the caller has.
 */
#ifndef MDLC_IMPLICIT_H
#define MDLC_IMPLICIT_H

#include "mdlc_linsys.h"
#include "mdlc_solver.h"

enum { JAC_SPARSE = 0, JAC_DENSE = 1, JAC_FD_COLORED = 2, JAC_FD_DENSE = 3 };

typedef struct {
    mdlc_linsys ls;
    int source;      /* JAC_* */
    int n_colors;    /* colored FD */
    int *color;      /* n: color of each column */
    double *dense;   /* analytic dense J gathered into the pattern: n*n scratch */
    double *xp, *fp; /* FD: perturbed state, its derivative */
    double *inc;     /* FD: increment of each column */
} mdlc_jac;

/* Pick the source and the storage for s->model. Returns MDLC_OK or MDLC_ERROR (reported). */
int mdlc_jac_init(mdlc_jac *J, mdlc_solver *s);
/* J at (t, x) into J->ls.J; f = f(t, x) (used by finite differences), scale
 * the per-state magnitudes. Returns MDLC_OK, MDLC_DISCARD (the model
 * discarded; try a smaller step) or MDLC_ERROR. Counts s->n_jevals. */
int mdlc_jac_eval(mdlc_jac *J, mdlc_solver *s, double t, const double *x, const double *f,
                  const double *scale);
void mdlc_jac_free(mdlc_jac *J);
/* "analytic sparse", ... for messages and --stats */
const char *mdlc_jac_source_name(const mdlc_jac *J);

/* sqrt(sum (y_i*w_i)^2 / n) */
double mdlc_wrms(int n, const double *y, const double *w);

/* dopri5 with stiffness detection (for auto): after mdlc_dopri5_detect_stiffness,
 * advance returns MDLC_WARNING at the first accepted point where the problem
 * looks stiff (s->t, x there). */
void mdlc_dopri5_detect_stiffness(mdlc_solver *s);

/* 1 when the model is stiff at the start for a run to t_end (see dopri5.c):
 * a dopri5 solver just initialized at (s->t, s->x). Costs up to 12 model
 * evaluations; 0 when t_end is not after s->t. */
int mdlc_dopri5_stiff_at_start(mdlc_solver *s, double t_end);

/* advance(s, tout) with subnormal numbers flushed to zero (x86-64 SSE; see
 * solver.c), the floating-point mode restored on return: bdf and dopri5. */
int mdlc_solver_advance_flushed(int (*advance)(mdlc_solver *, double), mdlc_solver *s,
                                double tout);

#endif
