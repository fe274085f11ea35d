/*
 * loop.c - hand-written test model with a 2x2 nonlinear algebraic loop
 * solved by mdlc_newton_solve inside evaluate:
 *   0 = y1^2 - y2,  0 = y1 + y2 - (x + x^2),  x' = -y1,  x(0) = 1.
 * The root next to the warm start is y1 = x, y2 = x^2, so x = exp(-t).
 */
#include "mdlc_model.h"
#include "mdlc_newton.h"

static const mdlc_var_info vars[] = {{"x", "", ""}, {"der(x)", "", ""}, {"y1", "", ""}, {"y2", "", ""}};
static const mdlc_param_info params[] = {{"x0", "", "", 1.0, MDLC_PARAM_FREE, ""}};
static const int state_idx[] = {0}, der_idx[] = {1};

static int residual(void *ctx, const double *z, double *r)
{
    double x = *(const double *)ctx;
    r[0] = z[0] * z[0] - z[1];
    r[1] = z[0] + z[1] - (x + x * x);
    return MDLC_OK;
}

static int jacobian(void *ctx, const double *z, double *J)
{
    (void)ctx;
    J[0] = 2.0 * z[0];
    J[1] = -1.0;
    J[2] = 1.0;
    J[3] = 1.0;
    return MDLC_OK;
}

static int bind(double *p)
{
    (void)p;
    return MDLC_OK;
}

static int evaluate(double t, const double *x, const double *p, double *v, double *dx)
{
    double work[MDLC_NEWTON_WORK(2)], z[2] = {v[2], v[3]}, xx = x[0];
    int iwork[MDLC_NEWTON_IWORK(2)];
    (void)t;
    (void)p;
    int st = mdlc_newton_solve(2, z, residual, jacobian, &xx, 1e-10, 50, work, iwork);
    if (st != MDLC_OK)
        return st;
    v[0] = x[0];
    v[2] = z[0];
    v[3] = z[1];
    v[1] = dx[0] = -z[0];
    return MDLC_OK;
}

static int initialize(double t, const double *p, double *x, double *v)
{
    double dx[1];
    x[0] = p[0];
    v[2] = 1.5; /* start values of the iteration variables */
    v[3] = 0.5;
    return evaluate(t, x, p, v, dx);
}

const mdlc_model mdlc_generated_model = {
    "Loop", "loop-guid", 1, 4, 1, vars, params, state_idx, der_idx,
    0.0, 2.0, 0.1, 1e-6, bind, initialize, evaluate, 0,
    0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
