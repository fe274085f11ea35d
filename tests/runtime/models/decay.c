/*
 * decay.c - hand-written test model: x' = -k*x, x(0) = x0, y = k2*x with
 * the computed parameter k2 = 2*k. Solution x = x0*exp(-k*t).
 * Parameters cover every kind: k, x0 free; k2 computed; n structural;
 * c constant.
 */
#include "mdlc_model.h"

static const mdlc_var_info vars[] = {
    {"x", "m", "decaying state"}, {"der(x)", "m/s", ""}, {"y", "", "2*k*x"}};
static const mdlc_param_info params[] = {
    {"k", "1/s", "rate", 1.0, MDLC_PARAM_FREE, ""},
    {"x0", "m", "start value", 1.0, MDLC_PARAM_FREE, ""},
    {"k2", "1/s", "twice the rate", 2.0, MDLC_PARAM_COMPUTED, "2*k"},
    {"n", "", "array size", 3.0, MDLC_PARAM_STRUCTURAL, ""},
    {"c", "", "a constant", 0.5, MDLC_PARAM_CONSTANT, ""}};
static const int state_idx[] = {0}, der_idx[] = {1};

static int bind(double *p)
{
    p[2] = 2.0 * p[0];
    return MDLC_OK;
}

static int evaluate(double t, const double *x, const double *p, double *v, double *dx)
{
    (void)t;
    dx[0] = -p[0] * x[0];
    v[0] = x[0];
    v[1] = dx[0];
    v[2] = p[2] * x[0];
    return MDLC_OK;
}

static int initialize(double t, const double *p, double *x, double *v)
{
    double dx[1];
    x[0] = p[1];
    return evaluate(t, x, p, v, dx);
}

const mdlc_model mdlc_generated_model = {
    "Decay", "decay-guid", 1, 3, 5, vars, params, state_idx, der_idx,
    0.0, 1.0, 0.1, 1e-6, bind, initialize, evaluate, 0,
    0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
