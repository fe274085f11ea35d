/*
 * thermal_grid.c - the ThermalGrid benchmark's right-hand side written by
 * hand, linked against the same runtime as a generated model (see
 * rc_circuit.c).
 *
 * An N x N plate of cells T_ij (C = 1, start 293.15 + i + j, i, j = 1..N),
 * a conductor G = 1 between neighbours, cell (1,1) tied to the boundary at
 * 273.15 K through G_sink = 10:
 *   C dT_ij/dt = sum over neighbours G*(T_nb - T_ij)  (+ G_sink*(T_b - T_11))
 * States row by row, as the generated simulator has them.
 * No Jacobian: the runtime's default (auto) stays with dopri5 on this model.
 * Build with -DGRID_N=<cells per side>.
 */
#include <stdio.h>

#include "mdlc_model.h"

#ifndef GRID_N
#define GRID_N 30
#endif

enum { N = GRID_N, N_STATES = N * N };

static const double C = 1.0, G = 1.0, G_SINK = 10.0, T_BOUNDARY = 273.15;

static mdlc_var_info vars[2 * N_STATES];
static char names[2 * N_STATES][40];
static int state_index[N_STATES], der_index[N_STATES];

/* the runtime reads vars[] (CSV header) before any model function runs */
__attribute__((constructor)) static void setup(void)
{
    for (int i = 0; i < N; i++)
        for (int j = 0; j < N; j++) {
            int c = i * N + j;
            snprintf(names[c], sizeof names[0], "cell[%d,%d].T", i + 1, j + 1);
            snprintf(names[N_STATES + c], sizeof names[0], "der(cell[%d,%d].T)", i + 1, j + 1);
            vars[c] = (mdlc_var_info){names[c], "K", ""};
            vars[N_STATES + c] = (mdlc_var_info){names[N_STATES + c], "K/s", ""};
            state_index[c] = c;
            der_index[c] = N_STATES + c;
        }
}

static int derivatives(double t, const double *x, const double *p, double *v, double *dx)
{
    (void)t; (void)p; (void)v;
    for (int i = 0; i < N; i++)
        for (int j = 0; j < N; j++) {
            int c = i * N + j;
            double heat_in = 0.0;
            if (i > 0)
                heat_in += G * (x[c - N] - x[c]);
            if (i + 1 < N)
                heat_in += G * (x[c + N] - x[c]);
            if (j > 0)
                heat_in += G * (x[c - 1] - x[c]);
            if (j + 1 < N)
                heat_in += G * (x[c + 1] - x[c]);
            dx[c] = heat_in / C;
        }
    dx[0] += G_SINK * (T_BOUNDARY - x[0]) / C;
    return MDLC_OK;
}

#include "handwritten.h"

static int initialize(double t, const double *p, double *x, double *v)
{
    for (int i = 0; i < N; i++)
        for (int j = 0; j < N; j++)
            x[i * N + j] = 293.15 + (i + 1) + (j + 1);
    static double dx[N_STATES];
    return evaluate(t, x, p, v, dx);
}

HANDWRITTEN_MODEL("ThermalGridHandwritten", 10.0, 1e-1);
