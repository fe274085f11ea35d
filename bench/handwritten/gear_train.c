/*
 * gear_train.c - the GearTrain benchmark's right-hand side written by hand,
 * linked against the same runtime as a generated model (see rc_circuit.c).
 *
 * Stage k = 1..N: inertia a_k (J_a = 0.01), an ideal gear (a_k.phi = r*b_k.phi,
 * r = 1.1), inertia b_k (J_b = 0.02), shaft k (c = 100, d = 0.1) from b_k to
 * a_{k+1} (to the load, J_L = 1, after the last stage); a motor torque 1 on
 * a_1, a bearing (d_bearing = 0.5) from the load to the housing. The gear ties
 * a_k to b_k rigidly: one state pair (phi_k, w_k) of b_k per stage, with the
 * inertia J_b + r^2*J_a seen at b_k:
 *   tau_k = c*(phi_ahead - phi_k) + d*(w_ahead - w_k)  (ahead: a_{k+1} = r*b_{k+1}, or the load)
 *   (J_b + r^2 J_a) dw_k/dt = r*tau_in,k + tau_k       (tau_in,1 = motor, tau_in,k = -tau_{k-1})
 *   J_L dw_L/dt = -tau_N - d_bearing*w_L
 * States phi_1, w_1, ..., phi_N, w_N, phi_L, w_L (all start at 0), as the
 * generated simulator has them (b[k].phi, b[k].w, load.phi, load.w).
 * No Jacobian: the runtime's default (auto) stays with dopri5 on this model.
 * Build with -DGEAR_N=<stages>.
 */
#include <stdio.h>

#include "mdlc_model.h"

#ifndef GEAR_N
#define GEAR_N 100
#endif

enum { N = GEAR_N, N_STATES = 2 * N + 2 };

static const double RATIO = 1.1, J_A = 0.01, J_B = 0.02, C = 100.0, D = 0.1;
static const double MOTOR = 1.0, J_LOAD = 1.0, D_BEARING = 0.5;

static mdlc_var_info vars[2 * N_STATES];
static char names[2 * N_STATES][40];
static int state_index[N_STATES], der_index[N_STATES];

/* the runtime reads vars[] (CSV header) before any model function runs */
__attribute__((constructor)) static void setup(void)
{
    for (int k = 0; k < N; k++) {
        snprintf(names[2 * k], sizeof names[0], "b[%d].phi", k + 1);
        snprintf(names[2 * k + 1], sizeof names[0], "b[%d].w", k + 1);
    }
    snprintf(names[2 * N], sizeof names[0], "load.phi");
    snprintf(names[2 * N + 1], sizeof names[0], "load.w");
    for (int j = 0; j < N_STATES; j++) {
        snprintf(names[N_STATES + j], sizeof names[0], "der(%s)", names[j]);
        vars[j] = (mdlc_var_info){names[j], j % 2 ? "rad/s" : "rad", ""};
        vars[N_STATES + j] = (mdlc_var_info){names[N_STATES + j], j % 2 ? "rad/s2" : "rad/s", ""};
        state_index[j] = j;
        der_index[j] = N_STATES + j;
    }
}

/* torque of shaft k+1 (0-based k), from b_k to the next stage's a (or the load) */
static double shaft(const double *x, int k)
{
    double scale = k + 1 < N ? RATIO : 1.0;
    return C * (scale * x[2 * k + 2] - x[2 * k]) + D * (scale * x[2 * k + 3] - x[2 * k + 1]);
}

static int derivatives(double t, const double *x, const double *p, double *v, double *dx)
{
    (void)t; (void)p; (void)v;
    const double j_stage = J_B + RATIO * RATIO * J_A;
    double tau_in = MOTOR;
    for (int k = 0; k < N; k++) {
        double tau = shaft(x, k);
        dx[2 * k] = x[2 * k + 1];
        dx[2 * k + 1] = (RATIO * tau_in + tau) / j_stage;
        tau_in = -tau;
    }
    dx[2 * N] = x[2 * N + 1];
    dx[2 * N + 1] = (tau_in - D_BEARING * x[2 * N + 1]) / J_LOAD;
    return MDLC_OK;
}

#include "handwritten.h"

static int initialize(double t, const double *p, double *x, double *v)
{
    for (int j = 0; j < N_STATES; j++)
        x[j] = 0.0;
    static double dx[N_STATES];
    return evaluate(t, x, p, v, dx);
}

HANDWRITTEN_MODEL("GearTrainHandwritten", 2.0, 1e-2);
