/*
 * A hand-written model with events, for the FMU core's event paths: x' = -k*x,
 * x(0) = 1; a time event every `period` seconds adds `kick` to x; with -DSTATE_EVENT
 * also a state event: when x falls to 0.5 it is reset to 1 (zero crossing / event
 * indicator z = x - 0.5).
 *
 * v = {x, der(x)}, p = {k, period, kick}. fmu_model.c below these definitions is the
 * hand-written counterpart of the generated one.
 */
#include <math.h>
#include <stddef.h>

#include "mdlc_fmu.h"
#include "mdlc_model.h"

static const mdlc_var_info vars[] = {{"x", "", "decaying state"}, {"der(x)", "", ""}};
static const mdlc_param_info params[] = {
    {"k", "1/s", "rate", 1.0, MDLC_PARAM_FREE, ""},
    {"period", "s", "time event period", 0.3, MDLC_PARAM_FREE, ""},
    {"kick", "", "added at each time event", 0.1, MDLC_PARAM_FREE, ""}};
static const int state_idx[] = {0}, der_idx[] = {1};

static int bind(double *p)
{
    (void)p;
    return MDLC_OK;
}

static int evaluate(double t, const double *x, const double *p, double *v, double *dx)
{
    (void)t;
    dx[0] = -p[0] * x[0];
    v[0] = x[0];
    v[1] = dx[0];
    return MDLC_OK;
}

static int initialize(double t, const double *p, double *x, double *v)
{
    double dx[1];
    x[0] = 1.0;
    return evaluate(t, x, p, v, dx);
}

static int jacobian(double t, const double *x, const double *p, double *v, double *J)
{
    double dx[1];
    J[0] = -p[0];
    return evaluate(t, x, p, v, dx);
}

/* time events: the multiples of `period` after 0 */
static int on_period(double t, const double *p)
{
    double n = t / p[1];
    return t > 1e-12 && fabs(n - floor(n + 0.5)) < 1e-9;
}

static int next_time_event(double t, const double *p, double *t_event)
{
    *t_event = (floor(t / p[1] + 1e-9) + 1.0) * p[1];
    return 1;
}

#ifdef STATE_EVENT
static const char *const crossing_text[] = {"x < 0.5 at events/model.c"};
static int zero_crossings(double t, const double *x, const double *p, const double *v, double *g)
{
    (void)t;
    (void)p;
    (void)v;
    g[0] = x[0] - 0.5;
    return MDLC_OK;
}
#define N_CROSSINGS 1
#define CROSSING_TEXT crossing_text
#define ZERO_CROSSINGS zero_crossings
#else
#define N_CROSSINGS 0
#define CROSSING_TEXT NULL
#define ZERO_CROSSINGS NULL
#endif

static int event_update(double t, double *x, const double *p, double *v, int initial, int *flags)
{
    double dx[1];
    *flags = 0;
    if (initial == MDLC_AT_TERMINAL)
        return MDLC_OK; /* no when-clause on terminal() */
    if (initial)
        return evaluate(t, x, p, v, dx);
#ifdef STATE_EVENT
    if (x[0] <= 0.5 + 1e-9) {
        x[0] = 1.0;
        *flags |= MDLC_EVENT_STATES_CHANGED;
    }
#endif
    if (on_period(t, p)) {
        x[0] += p[2];
        *flags |= MDLC_EVENT_STATES_CHANGED;
    }
    return evaluate(t, x, p, v, dx);
}

const mdlc_model mdlc_generated_model = {
    "Events", "{events-test-guid}", 1, 2, 3, vars, params, state_idx, der_idx,
    0.0, 2.0, 0.07, 1e-8, bind, initialize, evaluate, jacobian,
    0, NULL, NULL, NULL, NULL,
    2, N_CROSSINGS, CROSSING_TEXT, ZERO_CROSSINGS, event_update, next_time_event, NULL, NULL, NULL, NULL,
    1};

/* ---------------------------------------------------------------- fmu_model.c */

static const unsigned char ref_type[] = {0, 0, 0, 0, 0};
static const unsigned char ref_access[] = {1, 1, 2, 2, 2};
static const double state_nominal[] = {1.0};

const mdlc_fmu_info mdlc_fmu_generated_info = {
    5, ref_type, ref_access, state_nominal, 1, 1, 1, 0, NULL, NULL};
