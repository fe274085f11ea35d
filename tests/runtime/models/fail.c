/*
 * fail.c - hand-written test model that breaks after t_fail: x' = 1 until
 * then; afterwards evaluate returns MDLC_ERROR (mode 0), a NaN derivative
 * (mode 1) or MDLC_DISCARD (mode 2).
 */
#include <math.h>

#include "mdlc_model.h"

static const mdlc_var_info vars[] = {{"x", "", ""}, {"der(x)", "", ""}};
static const mdlc_param_info params[] = {{"t_fail", "s", "", 0.5, MDLC_PARAM_FREE, ""},
                                         {"mode", "", "0 error, 1 NaN, 2 discard", 0.0,
                                          MDLC_PARAM_FREE, ""}};
static const int state_idx[] = {0}, der_idx[] = {1};

static int bind(double *p)
{
    (void)p;
    return MDLC_OK;
}

static int evaluate(double t, const double *x, const double *p, double *v, double *dx)
{
    v[0] = x[0];
    v[1] = dx[0] = 1.0;
    if (t > p[0]) {
        if (p[1] == 0.0) {
            mdlc_report(MDLC_ERROR, "fail model: failing on purpose at t=%g", t);
            return MDLC_ERROR;
        }
        if (p[1] == 1.0) {
            v[1] = dx[0] = NAN;
            return MDLC_OK;
        }
        mdlc_report(MDLC_DISCARD, "fail model: discarding at t=%g", t);
        return MDLC_DISCARD;
    }
    return MDLC_OK;
}

static int initialize(double t, const double *p, double *x, double *v)
{
    double dx[1];
    x[0] = 0.0;
    return evaluate(t, x, p, v, dx);
}

const mdlc_model mdlc_generated_model = {
    "Fail", "fail-guid", 1, 2, 2, vars, params, state_idx, der_idx,
    0.0, 1.0, 0.1, 1e-6, bind, initialize, evaluate, 0,
    0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
