/*
 * rk4.c - the classic fixed-step 4th-order Runge-Kutta method.
 *
 * advance(tout) takes steps of s->h; the last one is shortened to land on
 * tout exactly (a remainder within 1e-9*h is folded into the previous step).
 * When a trial stage is discarded by the model (or is not finite), that step
 * is retried with half the size until it succeeds or falls below
 * mdlc_solver_hmin(t); then the normal step size is used again. With
 * s->one_step, advance returns after each step.
 * Return codes: see mdlc_solver.h.
 */
#include <stdlib.h>
#include <string.h>

#include "mdlc_report.h"
#include "mdlc_solver.h"

static int rk4_init(mdlc_solver *s)
{
    int n = s->model->n_states;
    if (!(s->h > 0)) {
        mdlc_report(MDLC_ERROR, "rk4: the step size must be positive (got %g)", s->h);
        return MDLC_ERROR;
    }
    s->work = calloc((size_t)(5 * n + 1), sizeof(double));
    if (!s->work) {
        mdlc_report(MDLC_ERROR, "rk4: out of memory");
        return MDLC_ERROR;
    }
    return MDLC_OK;
}

/* One step of size h from (s->t, s->x) with k1 = f(t, x) given; the result
 * goes to xn. Returns the status of the failing stage, or MDLC_OK. */
static int rk4_step(mdlc_solver *s, double h, const double *k1, double *k2, double *k3, double *k4,
                    double *xn)
{
    int n = s->model->n_states, st;
    const double *x = s->x;
    double t = s->t;
    for (int i = 0; i < n; i++)
        xn[i] = x[i] + 0.5 * h * k1[i];
    if ((st = mdlc_solver_eval(s, t + 0.5 * h, xn, k2)) != MDLC_OK)
        return st;
    for (int i = 0; i < n; i++)
        xn[i] = x[i] + 0.5 * h * k2[i];
    if ((st = mdlc_solver_eval(s, t + 0.5 * h, xn, k3)) != MDLC_OK)
        return st;
    for (int i = 0; i < n; i++)
        xn[i] = x[i] + h * k3[i];
    if ((st = mdlc_solver_eval(s, t + h, xn, k4)) != MDLC_OK)
        return st;
    for (int i = 0; i < n; i++)
        xn[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    return MDLC_OK;
}

static int rk4_advance(mdlc_solver *s, double tout)
{
    int n = s->model->n_states;
    double *k1 = s->work, *k2 = k1 + n, *k3 = k2 + n, *k4 = k3 + n, *xn = k4 + n;
    long steps = 0;
    while (s->t < tout) {
        double h = tout - s->t;
        int last = 1;
        if (h > s->h * (1.0 + 1e-9)) {
            /* the step t moves by (t + h rounds: far from t = 0 the state
             * would otherwise advance by more or less than the time) */
            h = (s->t + s->h) - s->t;
            last = 0;
        }
        int st = mdlc_solver_eval(s, s->t, s->x, k1);
        if (st != MDLC_OK)
            return mdlc_solver_fail(s->t, "model evaluation failed");
        while ((st = rk4_step(s, h, k1, k2, k3, k4, xn)) == MDLC_DISCARD) {
            h *= 0.5;
            last = 0;
            s->n_rejected++;
            if (!(h >= mdlc_solver_hmin(s->t)))
                return mdlc_solver_fail(s->t, "rk4: step size too small (h=%g)", h);
        }
        if (st != MDLC_OK)
            return mdlc_solver_fail(s->t, "model evaluation failed in the step starting");
        memcpy(s->x, xn, (size_t)n * sizeof *xn);
        s->t = last ? tout : s->t + h;
        s->n_steps++;
        if (s->one_step)
            return MDLC_OK;
        if (++steps > s->max_steps)
            return mdlc_solver_fail(s->t, "rk4: more than %ld steps in one output interval",
                                    s->max_steps);
    }
    return MDLC_OK;
}

static void rk4_free(mdlc_solver *s) { free(s->work); }

const mdlc_solver_ops mdlc_rk4_ops = {"rk4", 1, rk4_init, rk4_advance, rk4_free};
