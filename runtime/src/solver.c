/*
 * solver.c - what all integrators share: lookup by name, the init / advance
 * / free wrappers, the model-evaluation wrapper and failure messages.
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#if defined(__x86_64__) && defined(__SSE2__)
#include <xmmintrin.h>
#endif

#include "implicit.h"
#include "mdlc_report.h"
#include "mdlc_solver.h"

static const mdlc_solver_ops *const methods[] = {&mdlc_auto_ops, &mdlc_bdf_ops, &mdlc_dopri5_ops,
                                                 &mdlc_rk4_ops};

const mdlc_solver_ops *mdlc_solver_find(const char *name)
{
    for (size_t i = 0; i < sizeof methods / sizeof methods[0]; i++)
        if (strcmp(methods[i]->name, name) == 0)
            return methods[i];
    return NULL;
}

const char *mdlc_solver_names(void) { return "auto, bdf, dopri5, rk4"; }

int mdlc_solver_init(mdlc_solver *s, const mdlc_solver_ops *ops, const mdlc_model *model,
                     const double *p, double *x, double *v, double t0, double h, double tol)
{
    memset(s, 0, sizeof *s);
    s->ops = ops;
    s->model = model;
    s->p = p;
    s->x = x;
    s->v = v;
    s->t = t0;
    s->h = h;
    s->tol = tol;
    s->max_steps = 500000;
    s->current_method = ops->name;
    s->switch_time = NAN;
    return ops->init(s);
}

int mdlc_solver_advance(mdlc_solver *s, double tout)
{
    s->f_end = NULL; /* (a method that knows it sets it) */
    if (s->model->n_states == 0) { /* nothing to integrate */
        s->t = tout;
        return MDLC_OK;
    }
    return s->ops->advance(s, tout);
}

void mdlc_solver_free(mdlc_solver *s)
{
    if (s->ops)
        s->ops->free(s);
    s->work = NULL;
}

int mdlc_solver_restart(mdlc_solver *s, double t)
{
    mdlc_solver old = *s;
    mdlc_solver_free(s);
    *s = old; /* options and counters */
    s->work = NULL;
    s->f_end = NULL; /* it pointed into the old work */
    s->t = t;
    if (!s->ops->fixed_step)
        s->h = 0.0; /* automatic first step */
    return s->ops->init(s);
}

void mdlc_solver_get_stats(const mdlc_solver *s, mdlc_solver_stats *out)
{
    out->steps = s->n_steps;
    out->rejected = s->n_rejected;
    out->fevals = s->n_fevals;
    out->jevals = s->n_jevals;
    out->newton = s->n_newton;
    out->newton_fails = s->n_newton_fails;
    out->lu = s->n_lu;
    out->method = s->current_method ? s->current_method : (s->ops ? s->ops->name : "");
    out->switch_time = s->switch_time;
    out->switch_at_start = s->start_checked == 2;
    out->cpu_time = 0.0;
    out->state_events = out->time_events = out->step_events = 0;
}

int mdlc_all_finite(const double *a, size_t n)
{
    /* branch-free (no early exit: about twice as fast as isfinite in a loop
     * that stops at the first failure): an exponent of all ones (inf, NaN)
     * plus 2^52 carries into bit 63 */
    const uint64_t exponent = 0x7ff0000000000000u, carry = 0x0010000000000000u;
    uint64_t any = 0;
    size_t k = 0;
#if (defined(__GNUC__) || defined(__clang__)) && !defined(MDLC_NO_VECTOR)
    /* eight at a time in four two-lane accumulators (2.3x the scalar loop) */
    typedef uint64_t u64x2 __attribute__((vector_size(16)));
    const u64x2 ve = {exponent, exponent}, vc = {carry, carry};
    u64x2 acc0 = {0, 0}, acc1 = acc0, acc2 = acc0, acc3 = acc0, u0, u1, u2, u3;
    for (; k + 8 <= n; k += 8) {
        memcpy(&u0, &a[k], sizeof u0);
        memcpy(&u1, &a[k + 2], sizeof u1);
        memcpy(&u2, &a[k + 4], sizeof u2);
        memcpy(&u3, &a[k + 6], sizeof u3);
        acc0 |= (u0 & ve) + vc;
        acc1 |= (u1 & ve) + vc;
        acc2 |= (u2 & ve) + vc;
        acc3 |= (u3 & ve) + vc;
    }
    acc0 |= acc1 | acc2 | acc3;
    any = acc0[0] | acc0[1];
#endif
    for (; k < n; k++) {
        uint64_t u;
        memcpy(&u, &a[k], sizeof u);
        any |= (u & exponent) + carry;
    }
    return !(any >> 63);
}

int mdlc_solver_eval(mdlc_solver *s, double t, const double *x, double *dx)
{
    const mdlc_model *m = s->model;
    mdlc_report_clear();
    s->n_fevals++;
    /* only what dx needs: v is made complete by the caller (events.c) at accepted points */
    int st = m->derivatives ? m->derivatives(t, x, s->p, s->v, dx)
                            : m->evaluate(t, x, s->p, s->v, dx);
    if (st == MDLC_DISCARD)
        return MDLC_DISCARD;
    if (st != MDLC_OK && st != MDLC_WARNING)
        return MDLC_ERROR;
    if (mdlc_all_finite(dx, (size_t)m->n_states))
        return MDLC_OK;
    for (int k = 0; k < m->n_states; k++)
        if (!isfinite(dx[k])) {
            mdlc_report(MDLC_DISCARD, "the derivative of state '%s' is %g at t=%.15g",
                        m->vars[m->state_var_index[k]].name, dx[k], t);
            return MDLC_DISCARD;
        }
    return MDLC_OK;
}

int mdlc_solver_fail(double t, const char *fmt, ...)
{
    char what[512], msg[1600];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(what, sizeof what, fmt, ap);
    va_end(ap);
    if (mdlc_last_status() == MDLC_DISCARD && mdlc_last_message()[0])
        snprintf(msg, sizeof msg, "%s at t=%.15g; last model message: %s", what, t,
                 mdlc_last_message());
    else
        snprintf(msg, sizeof msg, "%s at t=%.15g", what, t);
    mdlc_report(MDLC_ERROR, "%s", msg);
    return MDLC_ERROR;
}

double mdlc_solver_hmin(double t) { return 1e-14 * fmax(1.0, fabs(t)); }

/* Subnormal numbers flushed to zero while `advance` runs (restored on return):
 * a stiff chain's far states, and the stages, Newton corrections and LU
 * solves on them, decay geometrically into the subnormal range, where every
 * operation costs ~100 cycles (5000-section ladder: 25% of a bdf run). Values
 * that small are far below any absolute tolerance. */
int mdlc_solver_advance_flushed(int (*advance)(mdlc_solver *, double), mdlc_solver *s,
                                double tout)
{
#if defined(__x86_64__) && defined(__SSE2__)
    unsigned int csr = _mm_getcsr();
    _mm_setcsr(csr | 0x8040); /* FTZ | DAZ */
    int st = advance(s, tout);
    _mm_setcsr(csr);
    return st;
#else
    return advance(s, tout);
#endif
}
