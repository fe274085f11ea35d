/*
 * simulate.c - the simulation loop (see mdlc_sim.h).
 *
 * bind_parameters, initialize(t0), evaluate(t0), the initialization event
 * (event_update with initial=1), row at t0; then for every further output
 * time: advance to it with the event search (events.c) and write the row.
 * At an event before (or at) the output time: a row with the left limit,
 * the event iteration, a row with the values after it, a solver restart;
 * an event at an output time stands for that time's row (no third row);
 * an event whose iteration changed nothing (x, v, flags) writes no rows,
 * and the solver goes on from where it was, without a restart, unless
 * something else happens before that point (mdlc_events_resume).
 * terminate() stops after the event's rows (success). A progress line is
 * drawn on stderr when it is a terminal and the run is not quiet.
 */
#define _POSIX_C_SOURCE 200112L
#include <float.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "mdlc_events.h"
#include "mdlc_report.h"
#include "mdlc_sim.h"

void mdlc_sim_default_options(const mdlc_model *model, mdlc_sim_options *o)
{
    o->start_time = model->start_time;
    o->stop_time = model->stop_time;
    o->interval = model->interval;
    o->tolerance = model->tolerance;
    o->step = 0.0;
    o->solver = &mdlc_auto_ops;
    o->quiet = 0;
    o->stats = NULL;
}

/* The number of intervals, computed in double (it may not fit a long). */
static double interval_count(const mdlc_sim_options *o)
{
    double span = o->stop_time - o->start_time;
    if (!(span > 0) || !(o->interval > 0))
        return 0.0;
    return ceil(span / o->interval - 1e-9);
}

/* Rows are counted in a long and their times are t0 + k*interval with k exact
 * in a double: at most 2^53 of them. */
#define MAX_INTERVALS 9007199254740991.0

int mdlc_sim_check_options(const mdlc_sim_options *o)
{
    double t0 = o->start_time, t1 = o->stop_time;
    if (!isfinite(t0) || !isfinite(t1) || !isfinite(o->interval) || !isfinite(o->tolerance)) {
        mdlc_report(MDLC_ERROR, "the start time, stop time, interval and tolerance must be finite"
                    " numbers");
        return MDLC_ERROR;
    }
    if (!(o->interval > 0)) {
        mdlc_report(MDLC_ERROR, "the output interval must be positive (got %g)", o->interval);
        return MDLC_ERROR;
    }
    if (t1 < t0) {
        mdlc_report(MDLC_ERROR, "the stop time (%g) is before the start time (%g)", t1, t0);
        return MDLC_ERROR;
    }
    if (!(o->tolerance > 0 && o->tolerance < 1)) {
        mdlc_report(MDLC_ERROR, "the tolerance must be between 0 and 1, exclusive (got %g)",
                    o->tolerance);
        return MDLC_ERROR;
    }
    if (!isfinite(t1 - t0)) {
        mdlc_report(MDLC_ERROR, "the time span from %g to %g is too large to compute with", t0, t1);
        return MDLC_ERROR;
    }
    double n = interval_count(o);
    if (!(n <= MAX_INTERVALS) || (double)LONG_MAX < n + 1) {
        mdlc_report(MDLC_ERROR, "%g output intervals of %g from %g to %g are too many to write"
                    " (at most %.0f); choose a larger interval", n, o->interval, t0, t1,
                    MAX_INTERVALS);
        return MDLC_ERROR;
    }
    /* consecutive output times must differ as doubles */
    double t_big = fmax(fabs(t0), fabs(t1));
    if (t1 > t0 && o->interval <= 4.0 * DBL_EPSILON * t_big) {
        mdlc_report(MDLC_ERROR, "the output interval %g is below the resolution of the time"
                    " values near %g (%g); choose a larger interval", o->interval, t_big,
                    DBL_EPSILON * t_big);
        return MDLC_ERROR;
    }
    return MDLC_OK;
}

long mdlc_sim_output_count(const mdlc_sim_options *o)
{
    double n = interval_count(o);
    if (!(n <= MAX_INTERVALS) || (double)LONG_MAX < n + 1)
        return -1;
    return 1 + (long)n;
}

double mdlc_sim_output_time(const mdlc_sim_options *o, long k)
{
    if (k + 1 >= mdlc_sim_output_count(o))
        return o->stop_time;
    return o->start_time + (double)k * o->interval;
}

/* Redraw the progress line when the percentage changed; returns it. */
static int progress(const mdlc_sim_options *o, double t, int last_pct)
{
    char line[96];
    double span = o->stop_time - o->start_time;
    int pct = span > 0 ? (int)(100.0 * (t - o->start_time) / span + 1e-9) : 100;
    if (pct != last_pct) {
        snprintf(line, sizeof line, "  t = %g / %g (%d%%)", t, o->stop_time, pct);
        mdlc_report_progress(line);
    }
    return pct;
}

/* MDLC_OK, or MDLC_ERROR (reported) naming the first non-finite variable. */
static int check_row(const mdlc_model *m, double t, const double *v)
{
    if (mdlc_all_finite(v, (size_t)m->n_vars))
        return MDLC_OK;
    for (int i = 0; i < m->n_vars; i++)
        if (!isfinite(v[i])) {
            mdlc_report(MDLC_ERROR, "variable '%s' is %g at t=%.15g (the row is not written)",
                        m->vars[i].name, v[i], t);
            return MDLC_ERROR;
        }
    return MDLC_OK;
}

/* Write the row (t, v) when it is finite; the time spent goes to *c_out. */
static int write_row(const mdlc_model *m, mdlc_csv *out, double t, const double *v,
                     clock_t *c_out)
{
    if (check_row(m, t, v) != MDLC_OK)
        return MDLC_ERROR;
    clock_t c1 = clock();
    int st = out ? mdlc_csv_write_row(out, t, v) : MDLC_OK;
    *c_out += clock() - c1;
    return st;
}

/* Whether a value differs by more than rounding (re-evaluating the same point
 * may change the last bits of a Newton block's unknowns). */
static int row_changed(int n, const double *a, const double *b)
{
    int changed = 0;
    for (int i = 0; i < n; i++) { /* no early exit, no call: the loop vectorizes */
        double size = fabs(a[i]) > 1.0 ? fabs(a[i]) : 1.0;
        changed |= fabs(a[i] - b[i]) > 1e-12 * size;
    }
    return changed;
}

/* The error control has cut the step to within 1e8 of the smallest step at
 * the solver's time: a blow-up (x' = x^2 near its pole) looks like this just
 * before the solver fails, and its last rows, though accepted, are values of
 * a solution the error test could no longer follow. */
static int collapsing(const mdlc_sim_options *o, const mdlc_solver *s)
{
    return !o->solver->fixed_step && s->model->n_states > 0 && s->h > 0 &&
           s->h < 1e8 * mdlc_solver_hmin(s->t);
}

static void terminated(double t)
{
    mdlc_report(MDLC_OK, "the model called terminate() at t=%.15g: the simulation stops there", t);
}

int mdlc_sim_run(const mdlc_model *m, const mdlc_sim_options *o, double *p, mdlc_csv *out)
{
    int ns = m->n_states, st = MDLC_ERROR, flags = 0, found;
    int n_work = m->n_work > m->n_vars ? m->n_work : m->n_vars;
    int show = !o->quiet && isatty(fileno(stderr)), pct = -1;
    double t = o->start_time;
    double h = o->solver->fixed_step ? (o->step > 0 ? o->step : o->interval) : 0.0;
    long n_out = mdlc_sim_output_count(o);
    if (mdlc_sim_check_options(o) != MDLC_OK)
        return MDLC_ERROR;
    double *x = calloc((size_t)ns + 1, sizeof *x), *dx = calloc((size_t)ns + 1, sizeof *dx);
    double *v = calloc((size_t)n_work + 1, sizeof *v);
    double *before = calloc((size_t)(n_work + ns) + 1, sizeof *before); /* x, v at the event */
    double *held = calloc((size_t)n_work + 1, sizeof *held), t_held = 0.0; /* a deferred row */
    double h_at_hold = 0.0;
    int holding = 0, suspect = 0, on_boundary = 0; /* suspect: held because the step had collapsed */
    mdlc_solver s = {0};
    mdlc_events ev = {0};
    clock_t c0 = clock(), c_out = 0;
    if (!x || !dx || !v || !before || !held) {
        mdlc_report(MDLC_ERROR, "out of memory");
        goto done;
    }
    mdlc_report_clear();
    if (m->bind_parameters(p) >= MDLC_DISCARD) {
        mdlc_solver_fail(t, "computing the bound parameters failed");
        goto done;
    }
    if (m->initialize(t, p, x, v) >= MDLC_DISCARD) {
        mdlc_solver_fail(t, "initialization failed");
        goto done;
    }
    if (m->evaluate(t, x, p, v, dx) >= MDLC_DISCARD) {
        mdlc_solver_fail(t, "model evaluation failed");
        goto done;
    }
    if (mdlc_events_init(&ev, m, p, x, v) != MDLC_OK)
        goto done;
    /* the initialization event: one row at the start time, the values after it */
    if (mdlc_events_handle(&ev, t, 1, &flags) != MDLC_OK)
        goto done;
    if (write_row(m, out, t, v, &c_out) != MDLC_OK)
        goto done;
    if (flags & MDLC_EVENT_TERMINATE) {
        terminated(t);
        st = MDLC_OK;
        goto done;
    }
    if (mdlc_solver_init(&s, o->solver, m, p, x, v, t, h, o->tolerance) != MDLC_OK)
        goto done;
    s.t_end = o->stop_time;
    for (long k = 1; k < n_out;) {
        double tout = mdlc_sim_output_time(o, k);
        s.exact_tout = k + 1 == n_out;
        if (mdlc_events_advance(&ev, &s, tout, &found) != MDLC_OK)
            goto done;
        t = s.t;
        /* a held output row: an event right after it (within 1e-10*max(1,|t|)) stands for it */
        if (holding && !(found && on_boundary && t - t_held <= 1e-10 * fmax(1.0, fabs(t))) &&
            write_row(m, out, t_held, held, &c_out) != MDLC_OK)
            goto done;
        holding = suspect = 0;
        if (!found) { /* v is consistent with (tout, x) */
            int collapsed = collapsing(o, &s);
            on_boundary = mdlc_events_on_boundary(&ev);
            if ((on_boundary || collapsed) && k + 1 < n_out) {
                /* some g is exactly 0 here: an event may follow at once; or the step
                 * has collapsed and a failure may follow: hold the row */
                memcpy(held, v, (size_t)n_work * sizeof *v);
                t_held = t;
                holding = 1;
                suspect = collapsed;
                h_at_hold = s.h;
            } else if (write_row(m, out, t, v, &c_out) != MDLC_OK) {
                goto done;
            }
            k++;
        } else { /* rows at the event: the left limit, then the values after it */
            memcpy(before, x, (size_t)ns * sizeof *x);
            memcpy(before + ns, v, (size_t)n_work * sizeof *v);
            if (mdlc_events_handle(&ev, t, 0, &flags) != MDLC_OK) {
                write_row(m, out, t, before + ns, &c_out);
                goto done;
            }
            /* an event that changed nothing (a g leaving exactly 0, e.g. `time < 0` at
             * the start) leaves no rows */
            int changed = flags != 0 || memcmp(before, x, (size_t)ns * sizeof *x) != 0 ||
                          memcmp(before + ns, v, (size_t)n_work * sizeof *v) != 0;
            if (changed && (write_row(m, out, t, before + ns, &c_out) != MDLC_OK ||
                            write_row(m, out, t, v, &c_out) != MDLC_OK))
                goto done;
            if (!changed && found == MDLC_FOUND_STATE_EVENT) {
                /* nothing to restart for: on from the end of the step that found it
                 * (the next advance writes the output row if that is tout) */
                int resumed = mdlc_events_resume(&ev, &s, t);
                if (resumed < 0)
                    goto done;
                if (resumed) {
                    t = s.t;
                    if (show)
                        pct = progress(o, t, pct);
                    continue;
                }
            }
            if (!changed && t >= tout - 1e-10 * fmax(1.0, fabs(tout)) &&
                write_row(m, out, t, v, &c_out) != MDLC_OK) /* the output row itself */
                goto done;
            /* an event at an output point: its two rows stand for the output row */
            if (t >= tout - 1e-10 * fmax(1.0, fabs(tout)))
                k++;
            if (flags & MDLC_EVENT_TERMINATE) {
                terminated(t);
                st = MDLC_OK;
                goto done;
            }
            if (mdlc_solver_restart(&s, t) != MDLC_OK)
                goto done;
        }
        if (show)
            pct = progress(o, t, pct);
    }
    /* the terminal event: terminal() is true; a row after it when it changed anything
     * (v first made consistent with (t, x) again: a solver restart evaluates ahead) */
    if (m->evaluate(t, x, p, v, dx) >= MDLC_DISCARD) {
        mdlc_solver_fail(t, "model evaluation failed");
        goto done;
    }
    /* (a model whose terminal event changes nothing needs no copy to compare with:
     * at 5000 RC sections the copy and the comparison were 5% of the run) */
    int may_change = m->event_update && !m->terminal_inert;
    if (may_change)
        memcpy(before + ns, v, (size_t)m->n_vars * sizeof *v);
    if (mdlc_events_handle(&ev, t, MDLC_AT_TERMINAL, &flags) != MDLC_OK)
        goto done;
    if (may_change && row_changed(m->n_vars, before + ns, v) &&
        write_row(m, out, t, v, &c_out) != MDLC_OK)
        goto done;
    st = MDLC_OK;
done:
    /* a row held at a collapsed step is dropped when the run failed with the step
     * still collapsed (not for a failed write, an assert at a normal step size) */
    if (holding && suspect && st != MDLC_OK && !(out && out->failed) && collapsing(o, &s))
        mdlc_report(MDLC_ERROR, "the row at t=%.15g is not written: the error control had cut the"
                    " step to %g there, and the solver failed right after it (the solution"
                    " probably grows without bound near t=%.15g)", t_held, h_at_hold, s.t);
    else if (holding)
        write_row(m, out, t_held, held, &c_out);
    if (show)
        mdlc_report_progress(NULL);
    if (st != MDLC_OK && out && out->rows > 0)
        mdlc_report(MDLC_ERROR, "simulation failed; %s keeps the results up to t=%g (%ld rows)",
                    out->path, out->last_time, out->rows);
    if (o->stats) {
        mdlc_solver_get_stats(&s, o->stats);
        o->stats->cpu_time = (double)(clock() - c0 - c_out) / CLOCKS_PER_SEC;
        o->stats->state_events = ev.state_events;
        o->stats->time_events = ev.time_events;
    }
    mdlc_solver_free(&s);
    mdlc_events_free(&ev);
    free(x);
    free(dx);
    free(v);
    free(before);
    free(held);
    return st;
}
