/*
 * stiff.c - hand-written stiff test models for the implicit solvers.
 *
 * heat_*: x' = k*(x_{i-1} - 2 x_i + x_{i+1}), i = 1..N (N = 50), x_0 = x_{N+1}
 * = 0, k = 1e4 (eigenvalues from about -38 to -4e4). With x_i(0) = s_1(i) +
 * s_N(i), s_j(i) = sin(i*j*pi/(N+1)), the solution is
 *     x_i(t) = exp(l_1 t) s_1(i) + exp(l_N t) s_N(i),  l_j = -4k sin^2(j*pi/(2(N+1))).
 * The variants differ only in the Jacobian they offer:
 *   heat_model        pattern + analytic sparse values
 *   heat_fd_model     pattern only (colored finite differences)
 *   heat_dense_model  analytic dense Jacobian, no pattern
 *   heat_none_model   nothing (dense finite differences)
 * The states are numbered in a scrambled order (state k is grid point
 * SCRAMBLE(k)), so the pattern is not banded until RCM renumbers it.
 *
 * rober_model: Robertson's chemical kinetics (Hairer & Wanner II, IV.1),
 *   y1' = -0.04 y1 + 1e4 y2 y3, y2' = 0.04 y1 - 1e4 y2 y3 - 3e7 y2^2,
 *   y3' = 3e7 y2^2, y(0) = (1, 0, 0); analytic dense Jacobian. The nominal
 *   values 1e-6 make the absolute tolerance tol*1e-6: y1 falls to 5e-8.
 */
#include <math.h>
#include <stdio.h>

#include "mdlc_model.h"

#define N 50
#define NNZ (3 * N - 2)
#define PI 3.14159265358979323846
/* grid point of state k: a permutation of 0..N-1 (7 and 50 are coprime) */
#define SCRAMBLE(k) (((k) * 7) % N)

static mdlc_var_info heat_vars[2 * N];
static const mdlc_param_info heat_params[] = {{"k", "", "diffusion rate", 1e4, MDLC_PARAM_FREE, ""}};
static int heat_state_idx[N], heat_der_idx[N], heat_colptr[N + 1], heat_rowind[NNZ];
static int grid_to_state[N];
static char names[2 * N][16];

static void heat_setup(void)
{
    static int done = 0;
    if (done)
        return;
    done = 1;
    for (int k = 0; k < N; k++) {
        grid_to_state[SCRAMBLE(k)] = k;
        heat_state_idx[k] = k;
        heat_der_idx[k] = N + k;
    }
    for (int k = 0; k < N; k++) {
        snprintf(names[k], sizeof names[k], "x[%d]", SCRAMBLE(k) + 1);
        snprintf(names[N + k], sizeof names[N + k], "der(x[%d])", SCRAMBLE(k) + 1);
        heat_vars[k].name = names[k];
        heat_vars[N + k].name = names[N + k];
        heat_vars[k].unit = heat_vars[N + k].unit = "";
        heat_vars[k].description = heat_vars[N + k].description = "";
    }
    /* column k (state k at grid point g): rows = the states at g-1, g, g+1, ascending */
    int q = 0;
    for (int k = 0; k < N; k++) {
        int g = SCRAMBLE(k), rows[3], nr = 0;
        for (int d = -1; d <= 1; d++)
            if (g + d >= 0 && g + d < N)
                rows[nr++] = grid_to_state[g + d];
        for (int a = 1; a < nr; a++) /* sort */
            for (int b = a; b > 0 && rows[b - 1] > rows[b]; b--) {
                int t = rows[b];
                rows[b] = rows[b - 1];
                rows[b - 1] = t;
            }
        heat_colptr[k] = q;
        for (int a = 0; a < nr; a++)
            heat_rowind[q++] = rows[a];
    }
    heat_colptr[N] = q;
}

static int heat_bind(double *p)
{
    (void)p;
    heat_setup();
    return MDLC_OK;
}

static double grid_value(const double *x, int g) { return g < 0 || g >= N ? 0.0 : x[grid_to_state[g]]; }

static int heat_evaluate(double t, const double *x, const double *p, double *v, double *dx)
{
    (void)t;
    heat_setup();
    for (int k = 0; k < N; k++) {
        int g = SCRAMBLE(k);
        dx[k] = p[0] * (grid_value(x, g - 1) - 2 * x[k] + grid_value(x, g + 1));
        v[k] = x[k];
        v[N + k] = dx[k];
    }
    return MDLC_OK;
}

/* the exact solution at grid point g (0-based) */
double heat_exact(double k, int g, double t);
double heat_exact(double k, int g, double t)
{
    double l1 = -4 * k * pow(sin(PI / (2.0 * (N + 1))), 2);
    double lN = -4 * k * pow(sin(N * PI / (2.0 * (N + 1))), 2);
    return exp(l1 * t) * sin((g + 1) * PI / (N + 1)) + exp(lN * t) * sin((g + 1) * N * PI / (N + 1));
}

static int heat_initialize(double t, const double *p, double *x, double *v)
{
    double dx[N];
    heat_setup();
    for (int k = 0; k < N; k++)
        x[k] = heat_exact(p[0], SCRAMBLE(k), 0.0);
    return heat_evaluate(t, x, p, v, dx);
}

static int heat_jac_sparse(double t, const double *x, const double *p, double *v, double *values)
{
    double dx[N];
    heat_evaluate(t, x, p, v, dx);
    for (int k = 0; k < N; k++)
        for (int q = heat_colptr[k]; q < heat_colptr[k + 1]; q++)
            values[q] = heat_rowind[q] == k ? -2 * p[0] : p[0];
    return MDLC_OK;
}

static int heat_jac_dense(double t, const double *x, const double *p, double *v, double *J)
{
    double dx[N];
    heat_evaluate(t, x, p, v, dx);
    for (int i = 0; i < N * N; i++)
        J[i] = 0.0;
    for (int k = 0; k < N; k++)
        for (int q = heat_colptr[k]; q < heat_colptr[k + 1]; q++)
            J[heat_rowind[q] * N + k] = heat_rowind[q] == k ? -2 * p[0] : p[0];
    return MDLC_OK;
}

const mdlc_model heat_model = {
    "Heat", "heat-guid", N, 2 * N, 1, heat_vars, heat_params, heat_state_idx, heat_der_idx,
    0.0, 0.05, 0.005, 1e-6, heat_bind, heat_initialize, heat_evaluate, NULL,
    NNZ, heat_colptr, heat_rowind, heat_jac_sparse, NULL, 0, 0, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, 0};
const mdlc_model heat_fd_model = {
    "HeatFD", "heat-guid", N, 2 * N, 1, heat_vars, heat_params, heat_state_idx, heat_der_idx,
    0.0, 0.05, 0.005, 1e-6, heat_bind, heat_initialize, heat_evaluate, NULL,
    NNZ, heat_colptr, heat_rowind, NULL, NULL, 0, 0, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, 0};
const mdlc_model heat_dense_model = {
    "HeatDense", "heat-guid", N, 2 * N, 1, heat_vars, heat_params, heat_state_idx, heat_der_idx,
    0.0, 0.05, 0.005, 1e-6, heat_bind, heat_initialize, heat_evaluate, heat_jac_dense,
    0, NULL, NULL, NULL, NULL, 0, 0, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, 0};
const mdlc_model heat_none_model = {
    "HeatNone", "heat-guid", N, 2 * N, 1, heat_vars, heat_params, heat_state_idx, heat_der_idx,
    0.0, 0.05, 0.005, 1e-6, heat_bind, heat_initialize, heat_evaluate, NULL,
    0, NULL, NULL, NULL, NULL, 0, 0, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, 0};

/* ---------------------------------------------------------------- Robertson */

static const mdlc_var_info rober_vars[] = {{"y1", "", ""}, {"y2", "", ""}, {"y3", "", ""},
                                           {"der(y1)", "", ""}, {"der(y2)", "", ""},
                                           {"der(y3)", "", ""}};
static const mdlc_param_info rober_params[] = {{"k1", "", "", 0.04, MDLC_PARAM_FREE, ""},
                                               {"k2", "", "", 3e7, MDLC_PARAM_FREE, ""},
                                               {"k3", "", "", 1e4, MDLC_PARAM_FREE, ""}};
static const int rober_state_idx[] = {0, 1, 2}, rober_der_idx[] = {3, 4, 5};
static const double rober_nominal[] = {1e-6, 1e-6, 1e-6};

static int rober_bind(double *p)
{
    (void)p;
    return MDLC_OK;
}

static int rober_evaluate(double t, const double *x, const double *p, double *v, double *dx)
{
    (void)t;
    dx[0] = -p[0] * x[0] + p[2] * x[1] * x[2];
    dx[1] = p[0] * x[0] - p[2] * x[1] * x[2] - p[1] * x[1] * x[1];
    dx[2] = p[1] * x[1] * x[1];
    for (int k = 0; k < 3; k++) {
        v[k] = x[k];
        v[3 + k] = dx[k];
    }
    return MDLC_OK;
}

static int rober_initialize(double t, const double *p, double *x, double *v)
{
    double dx[3];
    x[0] = 1.0;
    x[1] = x[2] = 0.0;
    return rober_evaluate(t, x, p, v, dx);
}

static int rober_jacobian(double t, const double *x, const double *p, double *v, double *J)
{
    double dx[3];
    rober_evaluate(t, x, p, v, dx);
    J[0] = -p[0];
    J[1] = p[2] * x[2];
    J[2] = p[2] * x[1];
    J[3] = p[0];
    J[4] = -p[2] * x[2] - 2 * p[1] * x[1];
    J[5] = -p[2] * x[1];
    J[6] = 0.0;
    J[7] = 2 * p[1] * x[1];
    J[8] = 0.0;
    return MDLC_OK;
}

const mdlc_model rober_model = {
    "Robertson", "rober-guid", 3, 6, 3, rober_vars, rober_params, rober_state_idx,
    rober_der_idx, 0.0, 40.0, 1.0, 1e-6, rober_bind, rober_initialize, rober_evaluate,
    rober_jacobian, 0, NULL, NULL, NULL, rober_nominal, 0, 0, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, 0};
