/*
 * oscillator.c - hand-written test model: x'' = -w^2 x - c x' as two states,
 * x(0) = 1, vx(0) = 0. Undamped (c = 0): x = cos(w t), vx = -w sin(w t).
 */
#include "mdlc_model.h"

static const mdlc_var_info vars[] = {
    {"x", "m", ""}, {"vx", "m/s", ""}, {"der(x)", "", ""}, {"der(vx)", "", ""}};
static const mdlc_param_info params[] = {{"w", "rad/s", "", 2.0, MDLC_PARAM_FREE, ""},
                                         {"c", "1/s", "damping", 0.0, MDLC_PARAM_FREE, ""}};
static const int state_idx[] = {0, 1}, der_idx[] = {2, 3};

static int bind(double *p)
{
    (void)p;
    return MDLC_OK;
}

static int evaluate(double t, const double *x, const double *p, double *v, double *dx)
{
    (void)t;
    dx[0] = x[1];
    dx[1] = -p[0] * p[0] * x[0] - p[1] * x[1];
    v[0] = x[0];
    v[1] = x[1];
    v[2] = dx[0];
    v[3] = dx[1];
    return MDLC_OK;
}

static int initialize(double t, const double *p, double *x, double *v)
{
    double dx[2];
    x[0] = 1.0;
    x[1] = 0.0;
    return evaluate(t, x, p, v, dx);
}

const mdlc_model mdlc_generated_model = {
    "Oscillator", "osc-guid", 2, 4, 2, vars, params, state_idx, der_idx,
    0.0, 10.0, 0.1, 1e-6, bind, initialize, evaluate, 0,
    0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
