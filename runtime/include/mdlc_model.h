/*
 * mdlc_model.h - the interface between a generated model and the runtime.
 *
 * The compiler generates one model.c that defines `mdlc_generated_model`
 * (a const mdlc_model) and the static functions it points to. The runtime
 * (solvers, Newton, CSV, CLI, later FMI glue) only ever talks to a model
 * through this struct, so the runtime is model-independent and compiled once.
 *
 * Data layout, all arrays owned by the caller:
 *   p[n_params]  parameter values (Real, Integer and Boolean all as double)
 *   x[n_states]  continuous states
 *   v[n_vars]    every model variable reported to users, in CSV column order
 *                (the CSV is `time`, then v[0..n_vars-1]); states come first,
 *                so v[state_var_index[k]] == x[k] after evaluate().
 *                v is persistent between calls: Newton blocks warm-start
 *                from the values left there by the previous call, and the
 *                variables that depend on parameters alone are computed by
 *                initialize() only (evaluate and derivatives read them), so
 *                v must come from initialize (or a copy of such a v).
 *   dx[n_states] state derivatives
 */
#ifndef MDLC_MODEL_H
#define MDLC_MODEL_H

#include "mdlc_status.h"

typedef struct {
    const char *name;        /* dotted model name, e.g. "R1.v", "R[3].i", "der(C.v)" */
    const char *unit;        /* "" when none */
    const char *description; /* "" when none */
} mdlc_var_info;

enum {
    MDLC_PARAM_FREE = 0,       /* may be changed with --param NAME=VALUE */
    MDLC_PARAM_COMPUTED = 1,   /* bound to other parameters; bind_parameters recomputes it */
    MDLC_PARAM_STRUCTURAL = 2, /* fixed at compile time (array size, condition) */
    MDLC_PARAM_CONSTANT = 3    /* a `constant` */
};

typedef struct {
    const char *name;
    const char *unit;
    const char *description;
    double default_value; /* the value at compile time */
    int kind;             /* MDLC_PARAM_* */
    const char *binding;  /* for COMPUTED: the binding as model text (for messages), else "" */
} mdlc_param_info;

typedef struct mdlc_model {
    const char *name;         /* the model's class name */
    const char *guid;         /* stable hash of the model structure (FMI token) */
    int n_states;
    int n_vars;
    int n_params;
    const mdlc_var_info *vars;     /* n_vars entries */
    const mdlc_param_info *params; /* n_params entries */
    const int *state_var_index;    /* n_states: index in v of state k */
    const int *der_var_index;      /* n_states: index in v of der(state k) */

    /* experiment(...) annotation; the simulator's defaults */
    double start_time;
    double stop_time;
    double interval;
    double tolerance;

    /* Recompute MDLC_PARAM_COMPUTED entries of p from the others (in place). */
    int (*bind_parameters)(double *p);

    /* Consistent initial values at time t: fills x (states) and v from the
     * start values and initial equations. */
    int (*initialize)(double t, const double *p, double *x, double *v);

    /* All variables v and the derivatives dx at (t, x). Returns MDLC_OK, or
     * MDLC_DISCARD when an algebraic loop failed (the solver retries with a
     * smaller step), or MDLC_ERROR. */
    int (*evaluate)(double t, const double *x, const double *p, double *v, double *dx);

    /* Dense Jacobian J = d(dx)/dx, row-major n_states x n_states
     * (J[i*n_states + j] = d dx_i / d x_j). May be NULL. v is work space as
     * in evaluate and is left consistent with (t, x). */
    int (*jacobian)(double t, const double *x, const double *p, double *v, double *J);

    /* ---- for implicit solvers; zero / NULL in a model that does not provide them */

    /* Sparsity pattern of d(dx)/dx, compressed sparse column: the nonzeros of
     * column j (d dx_i / d x_j for the rows i listed) are entries
     * jac_colptr[j] .. jac_colptr[j+1]-1, rows jac_rowind[k] ascending.
     * jac_colptr has n_states + 1 entries. jac_nnz == 0 or NULL pointers:
     * unknown (treated as dense). It may be a superset of the true pattern. */
    int jac_nnz;
    const int *jac_colptr;
    const int *jac_rowind;

    /* The jac_nnz nonzeros of d(dx)/dx in the order of the pattern above. May
     * be NULL: the runtime then uses finite differences, grouping columns with
     * disjoint rows. v is work space as in jacobian. */
    int (*jacobian_sparse)(double t, const double *x, const double *p, double *v, double *values);

    /* n_states typical magnitudes of the states (the `nominal` attribute, else
     * 1): adaptive methods use the absolute tolerance tol*state_nominal[k].
     * NULL: all 1. */
    const double *state_nominal;

    /* ---- events; zero / NULL in a model without discontinuities.
     * Between events every relation keeps the value it had at the last event
     * (evaluate is smooth); the runtime watches the zero-crossing functions,
     * stops at a root (or at a time event) and calls event_update there. */

    /* Length of v: the n_vars reported variables, then the model's event
     * memory (relation values, pre() values, sample and when flags), which
     * evaluate only reads. 0: n_vars. Callers allocate and save n_work. */
    int n_work;
    int n_zero_crossings;
    /* n_zero_crossings texts "relation at file:line:col" for messages */
    const char *const *zero_crossing_text;
    /* g[k], k < n_zero_crossings, at (t, x); v must be consistent with
     * (t, x) (evaluate was called there). An event is due when some g[k] is
     * nonzero with the other sign than at the last event; g == 0 counts as
     * no side (the runtime waits for the sign; see mdlc_events.h), so the
     * event's relations are evaluated where g is strictly past zero. */
    int (*zero_crossings)(double t, const double *x, const double *p, const double *v, double *g);
    /* The event iteration at t (v consistent with (t, x)): relations take
     * their values at t, when-clauses fire, discrete variables and pre()
     * values update until nothing changes; reinit() writes x. `initial` is
     * MDLC_AT_INITIALIZATION for the initialization event at the start time
     * (initial() is true, when-clauses on other conditions do not fire,
     * sample instants at the start time do), MDLC_AT_TERMINAL for the last
     * event at the end of a successful run (terminal() is true), else 0.
     * On return v is consistent with (t, x). *flags gets
     * MDLC_EVENT_* bits. Returns MDLC_OK, or MDLC_ERROR (reported: a failed
     * assert, an iteration that does not settle). */
    int (*event_update)(double t, double *x, const double *p, double *v, int initial, int *flags);
    /* The earliest time event strictly after t (sample instants): returns 1
     * and sets *t_event, or 0 when there is none. May be NULL. */
    int (*next_time_event)(double t, const double *p, double *t_event);
    /* assert()s of the continuous part at (t, v consistent): MDLC_OK,
     * MDLC_WARNING (reported, go on) or MDLC_ERROR (reported). May be NULL. */
    int (*check_assertions)(double t, const double *p, const double *v);

    /* ---- optional */

    /* dx at (t, x) like evaluate, computing only the variables that dx,
     * zero_crossings and check_assertions read: the other entries of v keep
     * their old values (call evaluate before reading them). The integrators
     * call this at every stage, the event search at every accepted step.
     * May be NULL: evaluate is used. */
    int (*derivatives)(double t, const double *x, const double *p, double *v, double *dx);

    /* n_vars hints for the result writer, or NULL: csv_same_as[k] = j >= 0
     * when v[k] is a copy of v[j] (j < k: connected pins, aliases), -j-2 when
     * it is the negative of v[j], -1 otherwise. The writer copies column j's
     * text when the values do agree, and formats v[k] when they do not. */
    const int *csv_same_as;

    /* n_zero_crossings flags, or NULL (none set): 1 where the zero crossing
     * is a relation of time with parameters alone (`time >= t0`), whose
     * instant next_time_event reports: the runtime stops there as at any
     * time event, so g need not be watched between events. */
    const unsigned char *zero_crossing_on_time;

    /* 1 when the terminal event (event_update with MDLC_AT_TERMINAL) changes
     * nothing: no when-clause reads terminal(). The runtime then writes no
     * row after it and need not keep v to compare. 0: it may change v. */
    int terminal_inert;
} mdlc_model;

/* event_update's `initial` argument: which special event this is */
enum {
    MDLC_AT_INITIALIZATION = 1, /* the initialization event: initial() is true */
    MDLC_AT_TERMINAL = 2        /* the end of a successful run: terminal() is true */
};

/* event_update *flags */
enum {
    MDLC_EVENT_STATES_CHANGED = 1, /* reinit() changed x: integrators restart */
    MDLC_EVENT_TERMINATE = 2       /* terminate() was called: stop after this event */
};

/* Defined by the generated model.c. */
extern const mdlc_model mdlc_generated_model;

#endif
