/*
 * ball.c - hand-written event model: a bouncing ball, written the way the
 * generated code works (relation memory and when flags in v after the
 * reported variables).
 *   der(h) = vel; der(vel) = -g;
 *   when h < 0 then reinit(vel, -e*vel); bounces = pre(bounces) + 1; end when;
 *   when bounces >= n_stop (n_stop > 0) then terminate("...");
 *   in the when: assert(bounces < n_assert) (n_assert > 0);
 *   assert(h > h_min) (continuous).
 * v: 0 h, 1 vel, 2 der(h), 3 der(vel), 4 bounces | 5 $rel (h < 0), 6 $when, 7 $pre(bounces)
 * p: h0, e, g, n_stop, n_assert, h_min
 */
#include <stddef.h>

#include "mdlc_model.h"

static const mdlc_var_info vars[] = {{"h", "m", "height"},  {"vel", "m/s", "velocity"},
                                     {"der(h)", "", ""},    {"der(vel)", "", ""},
                                     {"bounces", "", "impacts so far"}};
static const mdlc_param_info params[] = {
    {"h0", "m", "start height", 1.0, MDLC_PARAM_FREE, ""},
    {"e", "", "restitution", 0.8, MDLC_PARAM_FREE, ""},
    {"g", "m/s2", "gravity", 9.81, MDLC_PARAM_FREE, ""},
    {"n_stop", "", "terminate at this bounce (0: never)", 0.0, MDLC_PARAM_FREE, ""},
    {"n_assert", "", "assert bounces < n_assert (0: none)", 0.0, MDLC_PARAM_FREE, ""},
    {"h_min", "m", "assert h > h_min", -1.0, MDLC_PARAM_FREE, ""}};
static const int state_idx[] = {0, 1}, der_idx[] = {2, 3};
static const char *const crossing_text[] = {"h < 0 at ball.mdl:3:10"};

static int bind(double *p)
{
    (void)p;
    return MDLC_OK;
}

static int evaluate(double t, const double *x, const double *p, double *v, double *dx)
{
    (void)t;
    dx[0] = x[1];
    dx[1] = -p[2];
    v[0] = x[0];
    v[1] = x[1];
    v[2] = dx[0];
    v[3] = dx[1];
    return MDLC_OK;
}

static int initialize(double t, const double *p, double *x, double *v)
{
    double dx[2];
    x[0] = p[0];
    x[1] = 0.0;
    v[4] = 0.0;
    v[5] = x[0] < 0;
    v[6] = 0.0;
    v[7] = 0.0;
    return evaluate(t, x, p, v, dx);
}

static int zero_crossings(double t, const double *x, const double *p, const double *v, double *g)
{
    (void)t;
    (void)x;
    (void)p;
    g[0] = v[0] - 0.0;
    return MDLC_OK;
}

static int event_update(double t, double *x, const double *p, double *v, int initial, int *flags)
{
    double dx[2];
    *flags = 0;
    if (initial == MDLC_AT_TERMINAL)
        return MDLC_OK; /* no when-clause on terminal() */
    v[7] = v[4];
    for (int it = 0; it < 100; it++) {
        evaluate(t, x, p, v, dx);
        double rel = v[0] < 0;
        int changed = rel != v[5], reinit = 0;
        v[5] = rel;
        int fire = v[5] != 0 && v[6] == 0 && !initial;
        v[6] = v[5];
        if (fire) {
            x[1] = -p[1] * x[1];
            v[4] = v[7] + 1;
            reinit = 1;
            *flags |= MDLC_EVENT_STATES_CHANGED;
            if (p[4] > 0 && !(v[4] < p[4])) {
                mdlc_report(MDLC_ERROR, "assertion bounces < n_assert failed at t=%.15g "
                            "(ball.mdl:5:3)", t);
                return MDLC_ERROR;
            }
            if (p[3] > 0 && v[4] >= p[3]) {
                mdlc_report(MDLC_OK, "terminate: enough bounces (ball.mdl:6:3)");
                *flags |= MDLC_EVENT_TERMINATE;
            }
        }
        if (!changed && !reinit && v[4] == v[7])
            return evaluate(t, x, p, v, dx);
        v[7] = v[4];
    }
    mdlc_report(MDLC_ERROR, "the event iteration at t=%g does not settle (bounces)", t);
    return MDLC_ERROR;
}

static int check_assertions(double t, const double *p, const double *v)
{
    if (v[0] > p[5])
        return MDLC_OK;
    mdlc_report(MDLC_ERROR, "assertion h > h_min failed at t=%.15g (ball.mdl:7:3)", t);
    return MDLC_ERROR;
}

const mdlc_model mdlc_generated_model = {
    "Ball", "ball-guid", 2, 5, 6, vars, params, state_idx, der_idx,
    0.0, 3.0, 0.1, 1e-6, bind, initialize, evaluate, NULL,
    0, NULL, NULL, NULL, NULL,
    8, 1, crossing_text, zero_crossings, event_update, NULL, check_assertions, NULL, NULL, NULL, 1};
