/*
 * twocross.c - hand-written event model: simultaneous events.
 *   der(x) = 1; x(0) = 0;
 *   when x > a and x*x > a*a and (sample(ts, 100) or ts < 0) then y = pre(y) + 1;
 * Both relations cross at t = a; with ts = 0.5 and a = 0.5 - 1e-13 a time event
 * coincides with them too. One event iteration must see all of them: then y
 * becomes 1. n counts the event iterations after the initial one.
 * v: 0 x, 1 der(x), 2 y, 3 n | 4 $rel0, 5 $rel1, 6 $sample, 7 $when, 8 $pre(y)
 * p: a, ts
 */
#include <math.h>
#include <stddef.h>

#include "mdlc_model.h"

static const mdlc_var_info vars[] = {
    {"x", "", ""}, {"der(x)", "", ""}, {"y", "", "fired"}, {"n", "", "event iterations"}};
static const mdlc_param_info params[] = {
    {"a", "", "threshold", 0.5 - 1e-13, MDLC_PARAM_FREE, ""},
    {"ts", "s", "sample time (< 0: no sample)", 0.5, MDLC_PARAM_FREE, ""}};
static const int state_idx[] = {0}, der_idx[] = {1};
static const char *const crossing_text[] = {"x > a at two.mdl:2:8", "x*x > a*a at two.mdl:2:18"};

static int bind(double *p)
{
    (void)p;
    return MDLC_OK;
}

static int evaluate(double t, const double *x, const double *p, double *v, double *dx)
{
    (void)t;
    (void)p;
    dx[0] = 1.0;
    v[0] = x[0];
    v[1] = dx[0];
    return MDLC_OK;
}

static int initialize(double t, const double *p, double *x, double *v)
{
    double dx[1];
    x[0] = 0.0;
    v[2] = v[3] = v[6] = v[7] = 0.0;
    v[4] = x[0] > p[0];
    v[5] = x[0] * x[0] > p[0] * p[0];
    return evaluate(t, x, p, v, dx);
}

static int zero_crossings(double t, const double *x, const double *p, const double *v, double *g)
{
    (void)t;
    (void)x;
    g[0] = v[0] - p[0];
    g[1] = v[0] * v[0] - p[0] * p[0];
    return MDLC_OK;
}

static int next_time_event(double t, const double *p, double *t_event)
{
    *t_event = p[1];
    return p[1] > t;
}

static int event_update(double t, double *x, const double *p, double *v, int initial, int *flags)
{
    double dx[1];
    *flags = 0;
    if (initial == MDLC_AT_TERMINAL)
        return MDLC_OK; /* no when-clause on terminal() */
    if (!initial)
        v[3] += 1;
    v[6] = p[1] >= 0 && fabs(t - p[1]) <= 1e-9 * fmax(1.0, fabs(t));
    v[8] = v[2];
    for (int it = 0; it < 100; it++) {
        evaluate(t, x, p, v, dx);
        double r0 = v[0] > p[0], r1 = v[0] * v[0] > p[0] * p[0];
        int changed = r0 != v[4] || r1 != v[5];
        v[4] = r0;
        v[5] = r1;
        int c = v[4] != 0 && v[5] != 0 && (v[6] != 0 || p[1] < 0);
        int fire = c && v[7] == 0 && !initial;
        v[7] = c;
        if (fire)
            v[2] = v[8] + 1;
        if (!changed && v[2] == v[8])
            break;
        v[8] = v[2];
    }
    v[6] = 0.0;
    evaluate(t, x, p, v, dx);
    v[7] = v[4] != 0 && v[5] != 0 && p[1] < 0;
    return MDLC_OK;
}

const mdlc_model mdlc_generated_model = {
    "TwoCross", "twocross-guid", 1, 4, 2, vars, params, state_idx, der_idx,
    0.0, 1.0, 0.3, 1e-6, bind, initialize, evaluate, NULL,
    0, NULL, NULL, NULL, NULL,
    9, 2, crossing_text, zero_crossings, event_update, next_time_event, NULL, NULL, NULL, NULL, 1};
