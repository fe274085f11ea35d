/*
 * auto.c - the default method: dopri5 while the problem is not stiff, then
 * bdf for the rest of the run.
 *
 * dopri5 runs with stiffness detection (see dopri5.c: 8 accepted steps at
 * the stability boundary by the stages' eigenvalue estimate, h*|lambda| > 3,
 * or two spectral-radius checks with h*rho > 1.5); at the first accepted
 * point where it fires, the run continues with bdf from there (order 1, its
 * first step chosen afresh). Before the first step, when the caller gave the
 * end of the run (s->t_end), a model that is stiff over the whole run from
 * the start (a real decaying dominant mode, rho*(t_end - t0) > 1e4: see
 * mdlc_dopri5_stiff_at_start) goes to bdf at once: the explicit steps until
 * the detection fires (20-40 on a stiff RC ladder, and bdf's restart) cost
 * 10% of such a run. The switch is one-way: once stiff,
 * a model usually stays so (fast modes do not go away), and bdf is accurate
 * on non-stiff stretches too, only more expensive per step. Counters add
 * up over both methods; s->current_method and s->switch_time tell which
 * method is running and since when. A restart after an event stays with
 * the method in use.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "implicit.h"
#include "mdlc_report.h"
#include "mdlc_solver.h"

typedef struct {
    mdlc_solver inner;
    int stiff; /* inner is bdf */
} auto_work;

static void pull_counters(mdlc_solver *s, const mdlc_solver *in, const mdlc_solver *before)
{
    s->n_steps += in->n_steps - before->n_steps;
    s->n_rejected += in->n_rejected - before->n_rejected;
    s->n_fevals += in->n_fevals - before->n_fevals;
    s->n_jevals += in->n_jevals - before->n_jevals;
    s->n_newton += in->n_newton - before->n_newton;
    s->n_newton_fails += in->n_newton_fails - before->n_newton_fails;
    s->n_lu += in->n_lu - before->n_lu;
}

static int auto_init(mdlc_solver *s)
{
    auto_work *w = calloc(1, sizeof *w);
    s->work = w;
    if (!w) {
        mdlc_report(MDLC_ERROR, "auto: out of memory");
        return MDLC_ERROR;
    }
    /* a restart after an event (mdlc_solver_restart) keeps the method found stiff */
    w->stiff = !isnan(s->switch_time);
    int st = mdlc_solver_init(&w->inner, w->stiff ? &mdlc_bdf_ops : &mdlc_dopri5_ops, s->model,
                              s->p, s->x, s->v, s->t, s->h, s->tol);
    s->n_fevals += w->inner.n_fevals;
    if (st != MDLC_OK)
        return st;
    if (!w->stiff)
        mdlc_dopri5_detect_stiffness(&w->inner);
    s->current_method = w->inner.ops->name;
    return MDLC_OK;
}

/* continue with bdf from (t, s->x) */
static int switch_to_bdf(mdlc_solver *s, auto_work *w, double t)
{
    mdlc_solver_free(&w->inner);
    int st = mdlc_solver_init(&w->inner, &mdlc_bdf_ops, s->model, s->p, s->x, s->v, t, 0.0,
                              s->tol);
    s->n_fevals += w->inner.n_fevals;
    w->stiff = 1;
    s->current_method = "bdf";
    s->switch_time = t;
    return st;
}

static int auto_advance(mdlc_solver *s, double tout)
{
    auto_work *w = s->work;
    if (!s->start_checked && !w->stiff) {
        s->start_checked = 1;
        long fevals = w->inner.n_fevals;
        int stiff = mdlc_dopri5_stiff_at_start(&w->inner, s->t_end);
        s->n_fevals += w->inner.n_fevals - fevals;
        if (stiff) {
            s->start_checked = 2;
            int st = switch_to_bdf(s, w, s->t);
            if (st != MDLC_OK)
                return st;
        }
    }
    for (;;) {
        mdlc_solver before = w->inner;
        w->inner.max_steps = s->max_steps;
        w->inner.exact_tout = s->exact_tout;
        w->inner.one_step = s->one_step;
        int st = w->inner.ops->advance(&w->inner, tout);
        pull_counters(s, &w->inner, &before);
        s->t = w->inner.t;
        s->h = w->inner.h; /* the next step, as the caller may look at it */
        if (st != MDLC_WARNING) {
            s->f_end = w->inner.f_end;
            return st;
        }
        /* stiff: continue with bdf from the last accepted point */
        st = switch_to_bdf(s, w, w->inner.t);
        if (st != MDLC_OK || s->one_step) /* one_step: the stiff step was accepted */
            return st;
    }
}

static void auto_free(mdlc_solver *s)
{
    auto_work *w = s->work;
    if (!w)
        return;
    mdlc_solver_free(&w->inner);
    free(w);
}

const mdlc_solver_ops mdlc_auto_ops = {"auto", 0, auto_init, auto_advance, auto_free};
