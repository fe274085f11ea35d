/*
 * mass_spring_chain.c - the MassSpringChain benchmark's right-hand side
 * written by hand, linked against the same runtime as a generated model (see
 * rc_circuit.c).
 *
 * Masses m = 1 at s_k (start 1e-3*k, at rest), k = 1..N; link k (c = 1e3,
 * d = 1) from mass k-1 (the wall at 0 for k = 1) to mass k; a force F = 10
 * pulls the last mass (ten times what the start positions balance):
 *   f_k = c*(s_k - s_{k-1}) + d*(v_k - v_{k-1}),  m dv_k/dt = f_{k+1} - f_k  (f_{N+1} = F)
 * States in the generated simulator's order: s_1, v_1, s_2, v_2, ...
 * No Jacobian: the runtime's default (auto) stays with dopri5 on this model.
 * Build with -DMSC_N=<masses>.
 */
#include <stdio.h>

#include "mdlc_model.h"

#ifndef MSC_N
#define MSC_N 1000
#endif

enum { N = MSC_N, N_STATES = 2 * N };

static const double C = 1e3, D = 1.0, M = 1.0, F = 10.0;

static mdlc_var_info vars[2 * N_STATES];
static char names[2 * N_STATES][40];
static int state_index[N_STATES], der_index[N_STATES];

/* the runtime reads vars[] (CSV header) before any model function runs */
__attribute__((constructor)) static void setup(void)
{
    for (int k = 0; k < N; k++) {
        snprintf(names[2 * k], sizeof names[0], "mass[%d].s", k + 1);
        snprintf(names[2 * k + 1], sizeof names[0], "mass[%d].v", k + 1);
        vars[2 * k] = (mdlc_var_info){names[2 * k], "m", ""};
        vars[2 * k + 1] = (mdlc_var_info){names[2 * k + 1], "m/s", ""};
    }
    for (int j = 0; j < N_STATES; j++) {
        snprintf(names[N_STATES + j], sizeof names[0], "der(%s)", names[j]);
        vars[N_STATES + j] = (mdlc_var_info){names[N_STATES + j], j % 2 ? "m/s2" : "m/s", ""};
        state_index[j] = j;
        der_index[j] = N_STATES + j;
    }
}

/* tension of link k+1 (0-based k), from mass k-1 (or the wall) to mass k */
static double tension(const double *x, int k)
{
    double s_prev = k > 0 ? x[2 * k - 2] : 0.0, v_prev = k > 0 ? x[2 * k - 1] : 0.0;
    return C * (x[2 * k] - s_prev) + D * (x[2 * k + 1] - v_prev);
}

static int derivatives(double t, const double *x, const double *p, double *v, double *dx)
{
    (void)t; (void)p; (void)v;
    double f = tension(x, 0);
    for (int k = 0; k < N; k++) {
        double f_next = k + 1 < N ? tension(x, k + 1) : F;
        dx[2 * k] = x[2 * k + 1];
        dx[2 * k + 1] = (f_next - f) / M;
        f = f_next;
    }
    return MDLC_OK;
}

#include "handwritten.h"

static int initialize(double t, const double *p, double *x, double *v)
{
    for (int k = 0; k < N; k++) {
        x[2 * k] = 1e-3 * (k + 1);
        x[2 * k + 1] = 0.0;
    }
    static double dx[N_STATES];
    return evaluate(t, x, p, v, dx);
}

HANDWRITTEN_MODEL("MassSpringChainHandwritten", 1.0, 1e-2);
