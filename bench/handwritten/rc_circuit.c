/*
 * rc_circuit.c - the RC circuit benchmark's right-hand side written by hand,
 * linked against the same runtime (solvers, CLI, CSV) as a generated model:
 * the floor for the generated simulator's speed.
 *
 * Capacitor voltages x[k] (k = 0..N-1, section k+1): R_k = 1/k, C_k = 1/k^2,
 * node voltage left of R_1 is the 10 Hz sine source.
 *   C_k dx_k/dt = (x_{k-1} - x_k)/R_k - (x_k - x_{k+1})/R_{k+1}
 * Build with -DRC_N=<sections>.
 */
#include <math.h>
#include <stdio.h>

#include "mdlc_model.h"

#ifndef RC_N
#define RC_N 1000
#endif

enum { N = RC_N };

static mdlc_var_info vars[2 * N];
static char names[2 * N][32];
static int state_index[N], der_index[N];
static int colptr[N + 1], rowind[3 * N];
static double G[N + 1], Cinv[N];

/* the runtime reads vars[] (CSV header) before any model function runs */
__attribute__((constructor)) static void setup(void)
{
    for (int k = 0; k < N; k++) {
        snprintf(names[k], sizeof names[k], "C[%d].v", k + 1);
        snprintf(names[N + k], sizeof names[N + k], "der(C[%d].v)", k + 1);
        vars[k] = (mdlc_var_info){names[k], "V", ""};
        vars[N + k] = (mdlc_var_info){names[N + k], "V/s", ""};
        state_index[k] = k;
        der_index[k] = N + k;
        G[k] = (double)(k + 1);            /* 1/R_{k+1} */
        Cinv[k] = (double)(k + 1) * (k + 1); /* 1/C_{k+1} */
    }
    G[N] = 0.0; /* no resistor after the last section */
    /* tridiagonal pattern, column by column, rows ascending */
    int nz = 0;
    for (int j = 0; j < N; j++) {
        colptr[j] = nz;
        for (int i = j - 1; i <= j + 1; i++)
            if (i >= 0 && i < N)
                rowind[nz++] = i;
    }
    colptr[N] = nz;
}

static int bind_parameters(double *p)
{
    (void)p;
    return MDLC_OK;
}

static void rhs(double t, const double *x, double *dx)
{
    double left = sin(2.0 * 3.141592653589793 * 10.0 * t);
    for (int k = 0; k < N; k++) {
        double right = k + 1 < N ? x[k + 1] : 0.0;
        dx[k] = Cinv[k] * (G[k] * (left - x[k]) - G[k + 1] * (x[k] - right));
        left = x[k];
    }
}

static int evaluate(double t, const double *x, const double *p, double *v, double *dx)
{
    (void)p;
    rhs(t, x, dx);
    for (int k = 0; k < N; k++) {
        v[k] = x[k];
        v[N + k] = dx[k];
    }
    return MDLC_OK;
}

static int initialize(double t, const double *p, double *x, double *v)
{
    for (int k = 0; k < N; k++)
        x[k] = (double)(k + 1);
    double dx[N];
    return evaluate(t, x, p, v, dx);
}

static int jacobian_sparse(double t, const double *x, const double *p, double *v, double *values)
{
    (void)t; (void)x; (void)p; (void)v;
    int nz = 0;
    for (int j = 0; j < N; j++) {
        /* d dx_i / d x_j for i = j-1, j, j+1 */
        if (j > 0)
            values[nz++] = Cinv[j - 1] * G[j];
        values[nz++] = -Cinv[j] * (G[j] + G[j + 1]);
        if (j + 1 < N)
            values[nz++] = Cinv[j + 1] * G[j + 1];
    }
    return MDLC_OK;
}

const mdlc_model mdlc_generated_model = {
    .name = "RCCircuitHandwritten",
    .guid = "handwritten",
    .n_states = N,
    .n_vars = 2 * N,
    .n_params = 0,
    .vars = vars,
    .params = NULL,
    .state_var_index = state_index,
    .der_var_index = der_index,
    .start_time = 0.0,
    .stop_time = 10.0,
    .interval = 1e-2,
    .tolerance = 1e-6,
    .bind_parameters = bind_parameters,
    .initialize = initialize,
    .evaluate = evaluate,
    .jacobian = NULL,
    .jac_nnz = 3 * N - 2,
    .jac_colptr = colptr,
    .jac_rowind = rowind,
    .jacobian_sparse = jacobian_sparse,
};
