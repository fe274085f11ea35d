/*
 * handwritten.h - what the hand-written bench models without a Jacobian share:
 * no parameters, v = the states then their derivatives, and the model record.
 * Include it after N_STATES, vars[], state_index[], der_index[] and
 * derivatives() are defined; then define initialize() and write
 * HANDWRITTEN_MODEL("Name", stop_time, interval).
 */
#ifndef HANDWRITTEN_H
#define HANDWRITTEN_H

#include "mdlc_model.h"

static int bind_parameters(double *p)
{
    (void)p;
    return MDLC_OK;
}

static int evaluate(double t, const double *x, const double *p, double *v, double *dx)
{
    derivatives(t, x, p, v, dx);
    for (int j = 0; j < N_STATES; j++) {
        v[j] = x[j];
        v[N_STATES + j] = dx[j];
    }
    return MDLC_OK;
}

#define HANDWRITTEN_MODEL(model_name, stop, step)                                                  \
    const mdlc_model mdlc_generated_model = {                                                      \
        .name = model_name,                                                                        \
        .guid = "handwritten",                                                                     \
        .n_states = N_STATES,                                                                      \
        .n_vars = 2 * N_STATES,                                                                    \
        .n_params = 0,                                                                             \
        .vars = vars,                                                                              \
        .params = NULL,                                                                            \
        .state_var_index = state_index,                                                            \
        .der_var_index = der_index,                                                                \
        .start_time = 0.0,                                                                         \
        .stop_time = stop,                                                                         \
        .interval = step,                                                                          \
        .tolerance = 1e-6,                                                                         \
        .bind_parameters = bind_parameters,                                                        \
        .initialize = initialize,                                                                  \
        .evaluate = evaluate,                                                                      \
        .derivatives = derivatives,                                                                \
    }

#endif
