/*
 * events.c - integration that stops at events (see mdlc_events.h).
 *
 * One algorithm: step the solver one accepted step at a time; after each
 * step evaluate the model at its end and compare the signs of the zero
 * crossings with those at its start. A sign change means a root inside the
 * step: interpolate the state by the cubic Hermite polynomial through
 * (x, dx/dt) at both ends and bracket the earliest root with the Illinois
 * method (regula falsi that halves the retained end's value when the same
 * end moves twice, so the bracket shrinks on both sides; a secant point at
 * an end of the bracket is replaced by its midpoint, on the first iteration
 * by a point just inside that end). Time events are integration targets
 * that the solver hits exactly; a relation of time alone (the model's
 * zero_crossing_on_time) is one, so its g is not watched. An event that
 * changes nothing need not restart the solver (mdlc_events_resume).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "mdlc_events.h"
#include "mdlc_report.h"

#define ROOT_TOL 1e-12    /* bracket width, relative to max(1,|t|) */
#define MERGE_WINDOW 1e-10 /* later crossings within this join the event */
#define MAX_ROOT_ITERATIONS 200

int mdlc_events_init(mdlc_events *e, const mdlc_model *m, const double *p, double *x, double *v)
{
    int ns = m->n_states, nz = m->zero_crossings ? m->n_zero_crossings : 0;
    size_t n = (size_t)ns, z = (size_t)nz;
    memset(e, 0, sizeof *e);
    e->m = m;
    e->p = p;
    e->x = x;
    e->v = v;
    e->ns = ns;
    e->nz = nz;
    /* step by step only for what a time event cannot catch */
    int watched = 0;
    for (int k = 0; k < nz; k++)
        watched += !(m->zero_crossing_on_time && m->zero_crossing_on_time[k]);
    e->stepwise = watched > 0 || m->check_assertions != NULL;
    e->last_crossing = -1;
    e->mem = calloc(8 * n + 5 * z + 1, sizeof(double));
    if (!e->mem) {
        mdlc_report(MDLC_ERROR, "out of memory");
        return MDLC_ERROR;
    }
    e->x0 = e->mem;
    e->f0 = e->x0 + n;
    e->x1 = e->f0 + n;
    e->f1 = e->x1 + n;
    e->xb = e->f1 + n;
    e->fb = e->xb + n;
    e->xc = e->fb + n;
    e->fc = e->xc + n;
    e->g0 = e->fc + n;
    e->g1 = e->g0 + z;
    e->gb = e->g1 + z;
    e->gc = e->gb + z;
    e->side = e->gc + z;
    return MDLC_OK;
}

void mdlc_events_free(mdlc_events *e)
{
    free(e->mem);
    e->mem = NULL;
}

/* Evaluate at (t, x): dx/dt into f, the zero crossings into g; v complete
 * (evaluate) or only what dx, g and the assertions read (derivatives: the
 * search between events, which makes v complete before it returns). */
static int evaluate_point(mdlc_events *e, double t, const double *x, double *f, double *g,
                          int complete)
{
    const mdlc_model *m = e->m;
    int (*fn)(double, const double *, const double *, double *, double *) =
        complete || !m->derivatives ? m->evaluate : m->derivatives;
    mdlc_report_clear();
    if (fn(t, x, e->p, e->v, f) >= MDLC_DISCARD)
        return mdlc_solver_fail(t, "model evaluation failed");
    if (e->nz > 0 && m->zero_crossings(t, x, e->p, e->v, g) >= MDLC_DISCARD)
        return mdlc_solver_fail(t, "the zero-crossing functions failed");
    return MDLC_OK;
}

static int point(mdlc_events *e, double t, const double *x, double *f, double *g)
{
    return evaluate_point(e, t, x, f, g, 1);
}

/* the search between events: v holds what g and the assertions read */
static int search_point(mdlc_events *e, double t, const double *x, double *f, double *g)
{
    return evaluate_point(e, t, x, f, g, 0);
}

/* g_k is on the other side than at the last event (0 is no side yet). */
static int crossed(const mdlc_events *e, int k, double g)
{
    return g != 0.0 && (g > 0 ? 1.0 : -1.0) != e->side[k];
}

static int any_crossed(const mdlc_events *e, const double *g)
{
    for (int k = 0; k < e->nz; k++)
        if (crossed(e, k, g[k]))
            return 1;
    return 0;
}

/* some g_k not crossed in `before` has crossed in `after` */
static int more_crossed(const mdlc_events *e, const double *before, const double *after)
{
    for (int k = 0; k < e->nz; k++)
        if (!crossed(e, k, before[k]) && crossed(e, k, after[k]))
            return 1;
    return 0;
}

static void swap(double **a, double **b)
{
    double *t = *a;
    *a = *b;
    *b = t;
}

/* x(t) on the step [t0, t1] from the cubic Hermite interpolant. */
static void hermite(const mdlc_events *e, double t1, double t, double *x)
{
    double h = t1 - e->t0, s = h > 0 ? (t - e->t0) / h : 1.0, s2 = s * s, s3 = s2 * s;
    double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s, h01 = 3 * s2 - 2 * s3,
           h11 = s3 - s2;
    for (int i = 0; i < e->ns; i++)
        x[i] = h00 * e->x0[i] + h * (h10 * e->f0[i] + h11 * e->f1[i]) + h01 * e->x1[i];
}

static int assertions(const mdlc_events *e, double t)
{
    if (!e->m->check_assertions)
        return MDLC_OK;
    return e->m->check_assertions(t, e->p, e->v) >= MDLC_ERROR ? MDLC_ERROR : MDLC_OK;
}

/* The start at (t, x) once f0 and g0 hold the values there (v consistent):
 * the sides of the zero crossings, the assertions. */
static int started(mdlc_events *e, double t)
{
    e->t0 = t;
    memcpy(e->x0, e->x, (size_t)e->ns * sizeof *e->x);
    for (int k = 0; k < e->nz; k++)
        e->side[k] = e->g0[k] > 0 ? 1.0 : e->g0[k] < 0 ? -1.0 : 0.0;
    return assertions(e, t);
}

int mdlc_events_start(mdlc_events *e, double t)
{
    if (point(e, t, e->x, e->f0, e->g0) != MDLC_OK)
        return MDLC_ERROR;
    return started(e, t);
}

int mdlc_events_resume(mdlc_events *e, mdlc_solver *s, double t)
{
    const mdlc_model *m = e->m;
    double t1 = e->t_found, t_time;
    if (!(t1 >= t) || (m->next_time_event && m->next_time_event(t, e->p, &t_time) &&
                       t_time <= t1))
        return 0;
    memcpy(e->x, e->x1, (size_t)e->ns * sizeof *e->x);
    if (point(e, t1, e->x, e->fc, e->gc) != MDLC_OK)
        return -1;
    if (any_crossed(e, e->gc)) { /* another crossing after t: back to the event */
        memcpy(e->x, e->x0, (size_t)e->ns * sizeof *e->x);
        return point(e, t, e->x, e->f0, e->g0) == MDLC_OK ? 0 : -1;
    }
    s->t = t1;
    swap(&e->f0, &e->fc);
    swap(&e->g0, &e->gc);
    return started(e, t1) == MDLC_OK ? 1 : -1;
}

/* The earliest event in the step [t0, t1] (some g crossed between g0 and
 * g1): *te, with xb, gb at it. time_event_at_t1: t1 is a time event. */
static int locate(mdlc_events *e, double t1, int time_event_at_t1, double *te)
{
    int nz = e->nz;
    double tb = t1;
    memcpy(e->xb, e->x1, (size_t)e->ns * sizeof *e->x1);
    memcpy(e->gb, e->g1, (size_t)nz * sizeof *e->g1);
    for (int k = 0; k < nz; k++) {
        if (!crossed(e, k, e->gb[k]))
            continue; /* no root of g_k before the earliest found so far */
        double a = e->t0, fa = e->g0[k], b = tb, fb = e->gb[k];
        double tol = ROOT_TOL * fmax(1.0, fabs(b));
        int side = 0;
        for (int it = 0; it < MAX_ROOT_ITERATIONS && b - a > tol && fb != 0.0; it++) {
            double c = b - fb * (b - a) / (fb - fa);
            if (!(c > a + 0.25 * tol && c < b - 0.25 * tol)) {
                /* the secant points at an end of the bracket. On the first try, test
                 * just inside that end: a g that leaves 0 at the step's start
                 * (fa == 0, e.g. `time < 0`) then takes one evaluation, not the ~27
                 * bisections to narrow [t0, t1] to the tolerance; else bisect */
                if (it == 0 && c <= a + 0.25 * tol)
                    c = a + 0.5 * tol;
                else if (it == 0 && c >= b - 0.25 * tol)
                    c = b - 0.5 * tol;
                else
                    c = 0.5 * (a + b);
            }
            hermite(e, t1, c, e->xc);
            if (search_point(e, c, e->xc, e->fc, e->gc) != MDLC_OK)
                return MDLC_ERROR;
            if (crossed(e, k, e->gc[k])) { /* the root is in [a, c] */
                b = c;
                fb = e->gc[k];
                swap(&e->xb, &e->xc);
                swap(&e->gb, &e->gc);
                if (side == -1)
                    fa *= 0.5;
                side = -1;
            } else {
                a = c;
                fa = e->gc[k];
                if (side == 1)
                    fb *= 0.5;
                side = 1;
            }
        }
        tb = b;
        e->last_crossing = k;
    }
    /* crossings just after tb (or a time event at t1) join this event */
    double window = MERGE_WINDOW * fmax(1.0, fabs(tb));
    int pending = more_crossed(e, e->gb, e->g1);
    if (tb < t1 && t1 - tb <= window && (time_event_at_t1 || pending)) {
        tb = t1;
        memcpy(e->xb, e->x1, (size_t)e->ns * sizeof *e->x1);
        memcpy(e->gb, e->g1, (size_t)nz * sizeof *e->g1);
    } else if (tb < t1 && pending) {
        double tm = tb + window;
        hermite(e, t1, tm, e->xc);
        if (search_point(e, tm, e->xc, e->fc, e->gc) != MDLC_OK)
            return MDLC_ERROR;
        if (more_crossed(e, e->gb, e->gc)) {
            tb = tm;
            swap(&e->xb, &e->xc);
            swap(&e->gb, &e->gc);
        }
    }
    *te = tb;
    return MDLC_OK;
}

int mdlc_events_advance(mdlc_events *e, mdlc_solver *s, double tout, int *found)
{
    const mdlc_model *m = e->m;
    double target = tout, t_time;
    int time_event = 0, exact = s->exact_tout, st = MDLC_OK;
    long steps = 0;
    *found = 0;
    if (m->next_time_event && m->next_time_event(s->t, e->p, &t_time) &&
        t_time <= tout + MERGE_WINDOW * fmax(1.0, fabs(tout))) {
        target = t_time;
        time_event = 1;
    }
    if (!e->stepwise) { /* nothing to watch between time events */
        s->exact_tout = exact || time_event;
        st = mdlc_solver_advance(s, target);
        s->exact_tout = exact;
        if (st != MDLC_OK || mdlc_events_start(e, s->t) != MDLC_OK)
            return MDLC_ERROR;
        if (time_event) {
            *found = MDLC_FOUND_TIME_EVENT;
            e->time_events++;
        }
        return MDLC_OK;
    }
    s->one_step = 1;
    s->exact_tout = 1; /* never step past the target: the step is the search interval */
    while (s->t < target) {
        if (++steps > s->max_steps) {
            st = mdlc_solver_fail(s->t, "more than %ld steps in one output interval",
                                  s->max_steps);
            break;
        }
        if ((st = mdlc_solver_advance(s, target)) != MDLC_OK)
            break;
        double t1 = s->t, te;
        memcpy(e->x1, e->x, (size_t)e->ns * sizeof *e->x);
        if (s->f_end) { /* the solver's last evaluation was here: v is current */
            memcpy(e->f1, s->f_end, (size_t)e->ns * sizeof *e->f1);
            mdlc_report_clear();
            if (e->nz > 0 && m->zero_crossings(t1, e->x1, e->p, e->v, e->g1) >= MDLC_DISCARD) {
                st = mdlc_solver_fail(t1, "the zero-crossing functions failed");
                break;
            }
        } else if ((st = search_point(e, t1, e->x1, e->f1, e->g1)) != MDLC_OK) {
            break;
        }
        if (!any_crossed(e, e->g1)) {
            if ((st = assertions(e, t1)) != MDLC_OK)
                break;
            e->t0 = t1; /* the end of this step starts the next */
            swap(&e->x0, &e->x1);
            swap(&e->f0, &e->f1);
            swap(&e->g0, &e->g1);
            continue;
        }
        if ((st = locate(e, t1, time_event && t1 == target, &te)) != MDLC_OK)
            break;
        memcpy(e->x, e->xb, (size_t)e->ns * sizeof *e->x);
        s->t = te;
        if ((st = point(e, te, e->x, e->f1, e->g1)) != MDLC_OK)
            break;
        *found = MDLC_FOUND_STATE_EVENT;
        e->state_events++;
        e->t_found = t1;
        if (time_event && te == target) {
            *found |= MDLC_FOUND_TIME_EVENT;
            e->time_events++;
        }
        break;
    }
    s->one_step = 0;
    s->exact_tout = exact;
    if (st != MDLC_OK)
        return MDLC_ERROR;
    /* v complete at the point reached (an event's point was evaluated so already;
     * evaluate gives the same dx and g as derivatives: the same kernels) */
    if (!*found && m->derivatives && steps > 0 &&
        point(e, s->t, e->x0, e->fc, e->gc) != MDLC_OK)
        return MDLC_ERROR;
    if (!*found && time_event) {
        *found = MDLC_FOUND_TIME_EVENT;
        e->time_events++;
    }
    return MDLC_OK;
}

int mdlc_events_on_boundary(const mdlc_events *e)
{
    for (int k = 0; k < e->nz; k++)
        if (e->g0[k] == 0.0 && e->side[k] != 0.0)
            return 1;
    return 0;
}

int mdlc_events_handle(mdlc_events *e, double t, int initial, int *flags)
{
    const mdlc_model *m = e->m;
    *flags = 0;
    if (!initial) {
        /* the oldest of the last MDLC_STORM_EVENTS events, then this one */
        double span = MDLC_STORM_SPAN * fmax(1.0, fabs(t));
        double oldest = e->recent[e->n_events % MDLC_STORM_EVENTS];
        if (e->n_events >= MDLC_STORM_EVENTS && t - oldest < span) {
            int k = e->last_crossing;
            const char *text = k >= 0 && m->zero_crossing_text ? m->zero_crossing_text[k] : NULL;
            if (k < 0)
                mdlc_report(MDLC_ERROR, "event storm at t=%.15g: %d events within %.3g s (time "
                            "events only)", t, MDLC_STORM_EVENTS + 1, t - oldest);
            else if (text)
                mdlc_report(MDLC_ERROR, "event storm at t=%.15g: %d events within %.3g s; the zero"
                            " crossing involved: %s", t, MDLC_STORM_EVENTS + 1, t - oldest, text);
            else
                mdlc_report(MDLC_ERROR, "event storm at t=%.15g: %d events within %.3g s; the zero"
                            " crossing involved: number %d", t, MDLC_STORM_EVENTS + 1, t - oldest,
                            k);
            return MDLC_ERROR;
        }
        e->recent[e->n_events % MDLC_STORM_EVENTS] = t;
        e->n_events++;
    }
    if (m->event_update) {
        mdlc_report_clear();
        if (m->event_update(t, e->x, e->p, e->v, initial, flags) >= MDLC_DISCARD) {
            if (mdlc_last_status() < MDLC_ERROR) /* not reported by the model */
                mdlc_report(MDLC_ERROR, "the event iteration failed at t=%.15g", t);
            return MDLC_ERROR;
        }
    }
    if (initial == MDLC_AT_TERMINAL) /* nothing is integrated after it: only the assertions */
        return assertions(e, t);     /* (v is consistent: event_update evaluates what it changes) */
    return mdlc_events_start(e, t);
}
