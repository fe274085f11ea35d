/*
 * sampled.c - hand-written event model: a zero-order hold of cos(time).
 *   der(x) = u; when sample(start, period) then u = cos(time); end when;
 * The sample at the start time fires in the initialization event. n counts
 * the samples taken.
 * v: 0 x, 1 der(x), 2 u, 3 n | 4 $sample, 5 $when, 6 $pre(u), 7 $pre(n)
 * p: start, period
 */
#include <math.h>
#include <stddef.h>

#include "mdlc_model.h"

static const mdlc_var_info vars[] = {
    {"x", "", "integral of u"}, {"der(x)", "", ""}, {"u", "", "held cos(time)"}, {"n", "", ""}};
static const mdlc_param_info params[] = {
    {"start", "s", "first sample", 0.0, MDLC_PARAM_FREE, ""},
    {"period", "s", "sample period", 0.1, MDLC_PARAM_FREE, ""}};
static const int state_idx[] = {0}, der_idx[] = {1};

static int bind(double *p)
{
    (void)p;
    return MDLC_OK;
}

static int evaluate(double t, const double *x, const double *p, double *v, double *dx)
{
    (void)t;
    (void)p;
    dx[0] = v[2];
    v[0] = x[0];
    v[1] = dx[0];
    return MDLC_OK;
}

static int initialize(double t, const double *p, double *x, double *v)
{
    double dx[1];
    x[0] = 0.0;
    v[2] = v[3] = v[4] = v[5] = 0.0;
    return evaluate(t, x, p, v, dx);
}

static int next_time_event(double t, const double *p, double *t_event)
{
    double n = t < p[0] ? 0.0 : ceil((t - p[0]) / p[1]);
    while (p[0] + n * p[1] <= t)
        n += 1.0;
    *t_event = p[0] + n * p[1];
    return 1;
}

static int event_update(double t, double *x, const double *p, double *v, int initial, int *flags)
{
    double dx[1], n = floor((t - p[0]) / p[1] + 0.5);
    *flags = 0;
    if (initial == MDLC_AT_TERMINAL)
        return MDLC_OK; /* no when-clause on terminal() */
    v[4] = n >= 0 && fabs(t - (p[0] + n * p[1])) <= 1e-9 * fmax(1.0, fabs(t));
    v[6] = v[2];
    v[7] = v[3];
    for (int it = 0; it < 100; it++) {
        evaluate(t, x, p, v, dx);
        int fire = v[4] != 0 && v[5] == 0;
        v[5] = v[4];
        if (fire) {
            v[2] = cos(t);
            v[3] = v[7] + 1;
        }
        if (v[2] == v[6] && v[3] == v[7])
            break;
        v[6] = v[2];
        v[7] = v[3];
    }
    v[4] = 0.0; /* after the event: the sample flag is off again */
    v[5] = 0.0;
    return evaluate(t, x, p, v, dx);
}

const mdlc_model mdlc_generated_model = {
    "Sampled", "sampled-guid", 1, 4, 2, vars, params, state_idx, der_idx,
    0.0, 1.0, 0.1, 1e-8, bind, initialize, evaluate, NULL,
    0, NULL, NULL, NULL, NULL,
    8, 0, NULL, NULL, event_update, next_time_event, NULL, NULL, NULL, NULL, 1};
