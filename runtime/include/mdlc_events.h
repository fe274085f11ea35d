/*
 * mdlc_events.h - event-aware integration (events.c), shared by the
 * simulation loop (simulate.c) and FMU co-simulation (fmi/fmu_core.c).
 *
 * Usage:
 *   mdlc_events e;
 *   mdlc_events_init(&e, model, p, x, v);   // x, v: the solver's arrays
 *   mdlc_events_start(&e, t0);              // after initialize and the initial event
 *   loop: mdlc_events_advance(&e, &s, tout, &found);
 *         if (found) { ... mdlc_events_handle(&e, s.t, 0, &flags);
 *                      mdlc_solver_restart(&s, s.t); }  // (or mdlc_events_resume)
 *   mdlc_events_free(&e);
 *
 * State events. A zero crossing g[k] is due when, at the end of an accepted
 * step, it is nonzero with the other sign than at the last event (or the
 * start); g exactly 0 is no side yet (the relation's value there depends on
 * its operator): the runtime waits for the sign, and a g that was 0 at the
 * last event is due as soon as it is nonzero. The earliest root in the step is located
 * by the Illinois method on the step's cubic Hermite interpolant (x and
 * dx/dt at both ends) to a bracket of 1e-12*max(1,|t|); the event time is
 * the right end of the bracket (g has crossed there) and x the
 * interpolant's value at it. Crossings of other g within 1e-10*max(1,|t|)
 * after it (or a time event there) join the same event.
 *
 * Time events (model->next_time_event) are hit exactly: the solver lands on
 * them with exact_tout.
 *
 * Models with neither zero crossings nor assertions are integrated in one
 * go to the next output or time event; otherwise the solver runs one step
 * at a time (s->one_step, exact_tout) and check_assertions is called at
 * every accepted step without an event and at every (re)start point.
 *
 * Event storms (Zeno behaviour, chattering): more than MDLC_STORM_EVENTS
 * events within MDLC_STORM_SPAN*max(1,|t|) seconds fail the run with a
 * message naming the zero crossing involved. A 1 kHz sampled controller
 * (50 events in 0.05 s) is far from that.
 */
#ifndef MDLC_EVENTS_H
#define MDLC_EVENTS_H

#include "mdlc_model.h"
#include "mdlc_solver.h"

/* what mdlc_events_advance found (bits) */
enum { MDLC_FOUND_STATE_EVENT = 1, MDLC_FOUND_TIME_EVENT = 2 };

#define MDLC_STORM_EVENTS 50
#define MDLC_STORM_SPAN 1e-6

typedef struct {
    const mdlc_model *m;
    const double *p;
    double *x, *v;         /* the caller's arrays (those of the solver) */
    int ns, nz, stepwise;  /* stepwise: one solver step at a time */
    double t0;             /* start of the step being checked */
    double *x0, *f0, *g0;  /* state, derivative and zero crossings at t0 */
    double *x1, *f1, *g1;  /* at the end of the accepted step */
    double *xb, *gb, *fb;  /* at the right end of the root bracket */
    double *xc, *gc, *fc;  /* at a trial point */
    double *side;          /* sign of each g at the last event or start (0: exactly 0) */
    double *mem;
    double recent[MDLC_STORM_EVENTS]; /* times of the last events (ring) */
    long n_events;                    /* events handled (without the initial one) */
    long state_events, time_events;   /* counters for --stats */
    int last_crossing;                /* zero crossing of the last state event, or -1 */
    double t_found;                   /* end of the solver step that found the last state event */
} mdlc_events;

/* Allocate the work arrays. MDLC_OK or MDLC_ERROR (reported). */
int mdlc_events_init(mdlc_events *e, const mdlc_model *m, const double *p, double *x, double *v);
void mdlc_events_free(mdlc_events *e);
/* (Re)start at (t, x): evaluate there (v consistent), remember g and dx/dt,
 * check the assertions. MDLC_OK or MDLC_ERROR (reported). */
int mdlc_events_start(mdlc_events *e, double t);
/* Integrate with s from s->t (== the last start or stop point) towards tout.
 * *found = 0: s->t == tout. Otherwise s->t is the event time (<= tout; a
 * time event within 1e-10*max(1,|tout|) after tout is taken instead of
 * tout), x its left-limit state; the solver must be restarted after the
 * event is handled. v is consistent with (s->t, x) on return. MDLC_OK, or
 * MDLC_ERROR (reported; s->t, x at the last good point). s->exact_tout is
 * the caller's wish for tout and is left as it was. */
int mdlc_events_advance(mdlc_events *e, mdlc_solver *s, double tout, int *found);
/* After an advance without event: some g is exactly 0 at s->t (an event may
 * follow right after, e.g. `time >= 0.5` reached exactly at an output time). */
int mdlc_events_on_boundary(const mdlc_events *e);
/* The event iteration at t (v consistent with (t, x)): the storm check
 * (unless initial), model->event_update, then mdlc_events_start(t) (for the
 * terminal event, MDLC_AT_TERMINAL, only the assertions: nothing follows).
 * *flags gets the MDLC_EVENT_* bits. MDLC_OK or MDLC_ERROR (reported). */
int mdlc_events_handle(mdlc_events *e, double t, int initial, int *flags);
/* After a state event at t (found alone, no time event) whose iteration
 * changed nothing (x, v and no flags; e.g. a g leaving exactly 0 at the
 * start): when no other zero crossing and no time event comes before the
 * end t1 of the solver step that found it, go on from there without a
 * solver restart (the solver's own state is that of t1; a restart would
 * throw away its step size and history): s->t = t1, x and v at t1, and 1 is
 * returned. 0: restart at t as usual (x, v at t as before); -1: failed
 * (reported). The solver must not have been used since the event was found. */
int mdlc_events_resume(mdlc_events *e, mdlc_solver *s, double t);

#endif
