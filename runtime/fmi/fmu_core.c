/*
 * fmu_core.c - the model-independent FMU core (see mdlc_fmu.h).
 *
 * Evaluation is lazy: setters (time, states, parameters) only mark the
 * values stale; the first getter after them runs `evaluate` (or, in
 * initialization mode, bind_parameters + initialize + evaluate). v is kept
 * between calls, so Newton blocks warm-start from the previous point.
 */
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mdlc_fmu.h"
#include "mdlc_report.h"
#include "mdlc_sim.h"

/* length of v: the variables and the event memory */
static int work_size(const mdlc_model *m) { return m->n_work > m->n_vars ? m->n_work : m->n_vars; }

int mdlc_fmu_n_event_indicators(const mdlc_fmu *f)
{
    return f->model->zero_crossings ? f->model->n_zero_crossings : 0;
}

const char *const mdlc_fmu_log_category_names[MDLC_LOG_COUNT] = {
    "logEvents", "logStatusWarning", "logStatusDiscard", "logStatusError"};

/* ---------------------------------------------------------------- messages */

void mdlc_fmu_log(const mdlc_fmu *f, int status, int category, const char *fmt, ...)
{
    char message[2048];
    va_list ap;
    if (f == NULL || f->logger == NULL || category < 0 || category >= MDLC_LOG_COUNT ||
        !f->log_on[category])
        return;
    va_start(ap, fmt);
    vsnprintf(message, sizeof message, fmt, ap);
    va_end(ap);
    f->logger(f, status, mdlc_fmu_log_category_names[category], message);
}

int mdlc_fmu_fail(mdlc_fmu *f, int status, const char *fmt, ...)
{
    char message[2048];
    va_list ap;
    int category = status >= MDLC_ERROR     ? MDLC_LOG_ERROR
                   : status == MDLC_DISCARD ? MDLC_LOG_DISCARD
                                            : MDLC_LOG_WARNING;
    va_start(ap, fmt);
    vsnprintf(message, sizeof message, fmt, ap);
    va_end(ap);
    mdlc_fmu_log(f, status, category, "%s", message);
    if (status >= MDLC_ERROR)
        f->mode = MDLC_FMU_ERROR;
    return status;
}

static const char *mode_name(unsigned mode)
{
    switch (mode) {
    case MDLC_FMU_INSTANTIATED: return "the instantiated state";
    case MDLC_FMU_INIT: return "initialization mode";
    case MDLC_FMU_EVENT: return "event mode";
    case MDLC_FMU_CONT: return "continuous-time mode";
    case MDLC_FMU_STEP: return "step mode";
    case MDLC_FMU_TERMINATED: return "the terminated state";
    case MDLC_FMU_ERROR: return "the error state (only reset or free it)";
    default: return "an unknown state";
    }
}

int mdlc_fmu_allowed(mdlc_fmu *f, const char *fn, unsigned modes)
{
    if (f->mode & modes)
        return MDLC_OK;
    return mdlc_fmu_fail(f, MDLC_ERROR, "%s: not allowed in %s", fn, mode_name(f->mode));
}

int mdlc_fmu_set_debug_logging(mdlc_fmu *f, int on, size_t n, const char *const categories[])
{
    size_t i;
    int k;
    if (n > 0 && categories == NULL)
        return mdlc_fmu_fail(f, MDLC_ERROR, "SetDebugLogging: categories is NULL");
    if (n == 0) { /* debug logging: the categories that are off by default */
        f->log_on[MDLC_LOG_EVENTS] = (unsigned char)(on != 0);
        f->log_on[MDLC_LOG_DISCARD] = (unsigned char)(on != 0);
        return MDLC_OK;
    }
    for (i = 0; i < n; i++) {
        int found = 0;
        if (categories[i] == NULL)
            return mdlc_fmu_fail(f, MDLC_ERROR, "SetDebugLogging: category %lu is NULL",
                                 (unsigned long)i);
        for (k = 0; k < MDLC_LOG_COUNT; k++)
            if (strcmp(categories[i], mdlc_fmu_log_category_names[k]) == 0) {
                f->log_on[k] = (unsigned char)(on != 0);
                found = 1;
            }
        if (!found)
            return mdlc_fmu_fail(f, MDLC_ERROR, "SetDebugLogging: unknown log category '%s'",
                                 categories[i]);
    }
    return MDLC_OK;
}

/* Messages of the model and the solvers while one of our calls runs. */
static void on_report(void *ctx, int status, const char *message)
{
    const mdlc_fmu *f = (const mdlc_fmu *)ctx;
    int category = status >= MDLC_ERROR     ? MDLC_LOG_ERROR
                   : status == MDLC_DISCARD ? MDLC_LOG_DISCARD
                   : status == MDLC_WARNING ? MDLC_LOG_WARNING
                                            : MDLC_LOG_EVENTS;
    mdlc_fmu_log(f, status, category, "%s", message);
}

static void model_begin(mdlc_fmu *f)
{
    mdlc_report_set_handler(on_report, f);
    mdlc_report_clear();
}

static void model_end(void) { mdlc_report_set_handler(NULL, NULL); }

/* ---------------------------------------------------------------- life cycle */

static void *take(mdlc_fmu *f, size_t n, size_t size, int *ok)
{
    void *ptr = f->alloc(n > 0 ? n : 1, size);
    if (ptr == NULL)
        *ok = 0;
    return ptr;
}

static void drop_solver(mdlc_fmu *f)
{
    if (f->solver_ready)
        mdlc_solver_free(&f->solver);
    f->solver_ready = 0;
}

static void release_all(mdlc_fmu *f)
{
    void (*release)(void *) = f->release;
    drop_solver(f);
    mdlc_events_free(&f->events);
    release(f->p);
    release(f->x);
    release(f->dx);
    release(f->v);
    release(f->x_start);
    release(f->x_start_set);
    release(f->state_of_var);
    release(f->der_of_var);
    release(f->event_x);
    release(f->event_dx);
    release(f->event_v);
    if (f->jac)
        free(f->jac);
    free(f->z);
    release(f->name);
    release(f);
}

/* The live instances, a list through next_live: the FMI functions check their
 * instance argument against it, so a call on a freed instance (a second
 * FreeInstance, a DoStep after it) is refused instead of reading freed memory.
 * Instances are few; the walk is short. (Not locked: the runtime's message
 * buffer already asks that two instances not be called at once.) */
static mdlc_fmu *live_instances;

int mdlc_fmu_is_live(const void *p)
{
    const mdlc_fmu *f;
    for (f = live_instances; f != NULL; f = f->next_live)
        if ((const void *)f == p)
            return 1;
    return 0;
}

static void unregister(const mdlc_fmu *f)
{
    mdlc_fmu **link;
    for (link = &live_instances; *link != NULL; link = &(*link)->next_live)
        if (*link == f) {
            *link = f->next_live;
            return;
        }
}

mdlc_fmu *mdlc_fmu_new(const char *name, int cosim, const char *token,
                       void *(*alloc)(size_t, size_t), void (*release)(void *),
                       mdlc_fmu_logger logger, void *glue, int logging_on)
{
    const mdlc_model *m = &mdlc_generated_model;
    const mdlc_fmu_info *info = &mdlc_fmu_generated_info;
    mdlc_fmu probe, *f;
    int ok = 1, k;
    size_t len;

    /* a stack instance to log through until the real one exists */
    memset(&probe, 0, sizeof probe);
    probe.name = (char *)(name ? name : "?");
    probe.logger = logger;
    probe.glue = glue;
    probe.log_on[MDLC_LOG_ERROR] = 1;
    probe.log_on[MDLC_LOG_WARNING] = 1;
    if (name == NULL || name[0] == '\0') {
        mdlc_fmu_fail(&probe, MDLC_ERROR, "Instantiate: the instance name is missing");
        return NULL;
    }
    if (token == NULL || strcmp(token, m->guid) != 0) {
        mdlc_fmu_fail(&probe, MDLC_ERROR,
                      "Instantiate: the GUID / instantiation token '%s' is not this FMU's ('%s'):"
                      " the modelDescription.xml belongs to another build",
                      token ? token : "(null)", m->guid);
        return NULL;
    }
    if (cosim ? !info->co_simulation : !info->model_exchange) {
        mdlc_fmu_fail(&probe, MDLC_ERROR, "Instantiate: this FMU was built without %s",
                      cosim ? "co-simulation" : "model exchange");
        return NULL;
    }
    if (alloc == NULL || release == NULL) {
        alloc = calloc;
        release = free;
    }
    f = (mdlc_fmu *)alloc(1, sizeof *f);
    if (f == NULL) {
        mdlc_fmu_fail(&probe, MDLC_ERROR, "Instantiate: out of memory");
        return NULL;
    }
    memset(f, 0, sizeof *f);
    f->model = m;
    f->info = info;
    f->cosim = cosim;
    f->logger = logger;
    f->glue = glue;
    f->alloc = alloc;
    f->release = release;
    f->log_on[MDLC_LOG_ERROR] = 1;
    f->log_on[MDLC_LOG_WARNING] = 1;
    f->log_on[MDLC_LOG_EVENTS] = (unsigned char)(logging_on != 0);
    f->log_on[MDLC_LOG_DISCARD] = (unsigned char)(logging_on != 0);
    len = strlen(name);
    f->name = (char *)take(f, len + 1, 1, &ok);
    f->p = (double *)take(f, (size_t)m->n_params, sizeof(double), &ok);
    f->x = (double *)take(f, (size_t)m->n_states, sizeof(double), &ok);
    f->dx = (double *)take(f, (size_t)m->n_states, sizeof(double), &ok);
    f->v = (double *)take(f, (size_t)work_size(m), sizeof(double), &ok);
    f->x_start = (double *)take(f, (size_t)m->n_states, sizeof(double), &ok);
    f->x_start_set = (unsigned char *)take(f, (size_t)m->n_states, 1, &ok);
    f->state_of_var = (int *)take(f, (size_t)m->n_vars, sizeof(int), &ok);
    f->der_of_var = (int *)take(f, (size_t)m->n_vars, sizeof(int), &ok);
    f->event_x = (double *)take(f, (size_t)m->n_states, sizeof(double), &ok);
    f->event_dx = (double *)take(f, (size_t)m->n_states, sizeof(double), &ok);
    f->event_v = (double *)take(f, (size_t)work_size(m), sizeof(double), &ok);
    if (!ok) {
        mdlc_fmu_fail(&probe, MDLC_ERROR, "Instantiate: out of memory");
        release_all(f);
        return NULL;
    }
    if (mdlc_events_init(&f->events, m, f->p, f->x, f->v) != MDLC_OK) {
        mdlc_fmu_fail(&probe, MDLC_ERROR, "Instantiate: out of memory");
        release_all(f);
        return NULL;
    }
    memcpy(f->name, name, len + 1);
    for (k = 0; k < m->n_vars; k++)
        f->state_of_var[k] = f->der_of_var[k] = -1;
    for (k = 0; k < m->n_states; k++) {
        f->state_of_var[m->state_var_index[k]] = k;
        f->der_of_var[m->der_var_index[k]] = k;
    }
    mdlc_fmu_reset(f);
    f->next_live = live_instances;
    live_instances = f;
    mdlc_fmu_log(f, MDLC_OK, MDLC_LOG_EVENTS, "instantiated %s (%s) for %s", m->name, m->guid,
                 cosim ? "co-simulation" : "model exchange");
    return f;
}

void mdlc_fmu_free(mdlc_fmu *f)
{
    if (f == NULL || !mdlc_fmu_is_live(f))
        return;
    unregister(f);
    release_all(f);
}

int mdlc_fmu_reset(mdlc_fmu *f)
{
    const mdlc_model *m = f->model;
    int k;
    drop_solver(f);
    for (k = 0; k < m->n_params; k++)
        f->p[k] = m->params[k].default_value;
    for (k = 0; k < m->n_states; k++) {
        f->x[k] = f->dx[k] = f->x_start[k] = 0.0;
        f->x_start_set[k] = 0;
    }
    for (k = 0; k < work_size(m); k++)
        f->v[k] = 0.0;
    f->event_done = 0;
    f->model_terminated = 0;
    f->t = f->start_time = m->start_time;
    f->stop_time = m->stop_time;
    f->stop_defined = 0;
    f->tolerance = m->tolerance;
    f->values_stale = 1;
    f->init_stale = 1;
    f->last_successful_time = f->t;
    f->resume_h = 0.0;
    f->stiff_checked = 0;
    f->event_cached = 0;
    f->mode = MDLC_FMU_INSTANTIATED;
    return MDLC_OK;
}

/* ---------------------------------------------------------------- evaluation */

/* bind parameters, initialize at the start time, apply set start values, evaluate */
static int compute_initial(mdlc_fmu *f)
{
    const mdlc_model *m = f->model;
    int st, k, override = 0;
    model_begin(f);
    st = m->bind_parameters(f->p);
    if (st >= MDLC_DISCARD) {
        model_end();
        return mdlc_fmu_fail(f, MDLC_ERROR, "computing the bound parameters failed");
    }
    f->t = f->start_time;
    st = m->initialize(f->t, f->p, f->x, f->v);
    if (st >= MDLC_DISCARD) {
        model_end();
        return mdlc_fmu_fail(f, MDLC_ERROR, "initialization failed at t=%.15g", f->t);
    }
    for (k = 0; k < m->n_states; k++)
        if (f->x_start_set[k]) {
            f->x[k] = f->x_start[k];
            override = 1;
        }
    st = m->evaluate(f->t, f->x, f->p, f->v, f->dx);
    model_end();
    if (st >= MDLC_DISCARD)
        return mdlc_fmu_fail(f, MDLC_ERROR, "model evaluation failed at the start time t=%.15g",
                             f->t);
    f->init_stale = 0;
    f->values_stale = 0;
    mdlc_fmu_log(f, MDLC_OK, MDLC_LOG_EVENTS, "initial values computed at t=%.15g%s", f->t,
                 override ? " (with start values set by the importer)" : "");
    return MDLC_OK;
}

/* v and dx consistent with (t, x, p) */
static int refresh(mdlc_fmu *f)
{
    const mdlc_model *m = f->model;
    int st;
    if (f->mode == MDLC_FMU_ERROR)
        return MDLC_OK; /* report what is there */
    if (f->mode == MDLC_FMU_INIT || f->mode == MDLC_FMU_INSTANTIATED) {
        if (f->init_stale)
            return compute_initial(f);
        return MDLC_OK;
    }
    if (!f->values_stale)
        return MDLC_OK;
    if (f->event_cached && f->t == f->event_t &&
        (m->n_states == 0 || memcmp(f->x, f->event_x, sizeof(double) * (size_t)m->n_states) == 0)) {
        memcpy(f->v, f->event_v, sizeof(double) * (size_t)work_size(m));
        if (m->n_states > 0)
            memcpy(f->dx, f->event_dx, sizeof(double) * (size_t)m->n_states);
        f->values_stale = 0;
        return MDLC_OK;
    }
    model_begin(f);
    st = m->evaluate(f->t, f->x, f->p, f->v, f->dx);
    model_end();
    if (st == MDLC_DISCARD)
        return mdlc_fmu_fail(f, MDLC_DISCARD, "the model could not be evaluated at t=%.15g: %s",
                             f->t, mdlc_last_message());
    if (st >= MDLC_ERROR)
        return mdlc_fmu_fail(f, MDLC_ERROR, "model evaluation failed at t=%.15g", f->t);
    f->values_stale = 0;
    return MDLC_OK;
}

/* The event iteration at f->t (initial: the initialization event). The flags go to
 * f->event_flags; a co-simulation integrator restarts afterwards. */
static int handle_event(mdlc_fmu *f, int initial)
{
    const mdlc_model *m = f->model;
    int st, flags = 0;
    f->event_flags = 0;
    f->event_done = 1;
    if (m->event_update == NULL)
        return MDLC_OK;
    if (refresh(f) != MDLC_OK)
        return MDLC_ERROR;
    model_begin(f);
    st = m->event_update(f->t, f->x, f->p, f->v, initial, &flags);
    model_end();
    if (st >= MDLC_DISCARD)
        return mdlc_fmu_fail(f, MDLC_ERROR, "the event at t=%.15g failed", f->t);
    f->values_stale = 1;
    f->event_cached = 0;
    f->event_flags = flags;
    if (flags & MDLC_EVENT_TERMINATE)
        f->model_terminated = 1;
    if (!f->cosim) { /* the values at the event point stay those of the event iteration */
        if (refresh(f) != MDLC_OK)
            return MDLC_ERROR;
        f->event_t = f->t;
        if (m->n_states > 0) {
            memcpy(f->event_x, f->x, sizeof(double) * (size_t)m->n_states);
            memcpy(f->event_dx, f->dx, sizeof(double) * (size_t)m->n_states);
        }
        memcpy(f->event_v, f->v, sizeof(double) * (size_t)work_size(m));
        f->event_cached = 1;
    }
    mdlc_fmu_log(f, MDLC_OK, MDLC_LOG_EVENTS, "%sevent at t=%.15g%s%s",
                 initial ? "initialization " : "", f->t,
                 flags & MDLC_EVENT_STATES_CHANGED ? " (states re-initialized)" : "",
                 flags & MDLC_EVENT_TERMINATE ? " (terminate() called)" : "");
    return MDLC_OK;
}

/* ---------------------------------------------------------------- modes */

int mdlc_fmu_setup(mdlc_fmu *f, const char *fn, int tolerance_defined, double tolerance,
                   double start_time, int stop_defined, double stop_time)
{
    if (mdlc_fmu_allowed(f, fn, MDLC_FMU_INSTANTIATED) != MDLC_OK)
        return MDLC_ERROR;
    if (!isfinite(start_time))
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: the start time is not finite", fn);
    if (stop_defined && !(stop_time >= start_time))
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: the stop time %g is before the start time %g", fn,
                             stop_time, start_time);
    if (tolerance_defined) {
        if (!(tolerance > 0 && tolerance < 1)) /* a relative error, as the simulator's */
            return mdlc_fmu_fail(f, MDLC_ERROR, "%s: the tolerance must lie between 0 and 1 "
                                 "(got %g)", fn, tolerance);
        f->tolerance = tolerance;
    }
    f->start_time = f->t = start_time;
    f->stop_defined = stop_defined != 0;
    f->stop_time = stop_defined ? stop_time : f->model->stop_time;
    f->init_stale = 1;
    return MDLC_OK;
}

int mdlc_fmu_enter_init(mdlc_fmu *f, const char *fn)
{
    if (mdlc_fmu_allowed(f, fn, MDLC_FMU_INSTANTIATED) != MDLC_OK)
        return MDLC_ERROR;
    f->mode = MDLC_FMU_INIT;
    f->init_stale = 1;
    return MDLC_OK;
}

int mdlc_fmu_exit_init(mdlc_fmu *f, const char *fn)
{
    if (mdlc_fmu_allowed(f, fn, MDLC_FMU_INIT) != MDLC_OK)
        return MDLC_ERROR;
    if (f->init_stale && compute_initial(f) != MDLC_OK)
        return MDLC_ERROR;
    f->mode = (!f->cosim || f->event_mode_used) ? MDLC_FMU_EVENT : MDLC_FMU_STEP;
    if (handle_event(f, 1) != MDLC_OK) /* the initialization event */
        return MDLC_ERROR;
    f->last_successful_time = f->t;
    mdlc_fmu_log(f, MDLC_OK, MDLC_LOG_EVENTS, "%s: initialized at t=%.15g", fn, f->t);
    return MDLC_OK;
}

int mdlc_fmu_enter_event_mode(mdlc_fmu *f, const char *fn)
{
    unsigned modes = MDLC_FMU_EVENT | MDLC_FMU_CONT;
    if (f->cosim)
        modes = f->event_mode_used ? MDLC_FMU_STEP | MDLC_FMU_EVENT : 0u;
    if (mdlc_fmu_allowed(f, fn, modes) != MDLC_OK)
        return MDLC_ERROR;
    f->mode = MDLC_FMU_EVENT;
    return MDLC_OK;
}

int mdlc_fmu_enter_continuous_mode(mdlc_fmu *f, const char *fn)
{
    if (mdlc_fmu_allowed(f, fn, f->cosim ? 0u : MDLC_FMU_EVENT) != MDLC_OK)
        return MDLC_ERROR;
    f->mode = MDLC_FMU_CONT;
    return MDLC_OK;
}

int mdlc_fmu_enter_step_mode(mdlc_fmu *f, const char *fn)
{
    if (mdlc_fmu_allowed(f, fn, f->cosim ? MDLC_FMU_EVENT : 0u) != MDLC_OK)
        return MDLC_ERROR;
    f->mode = MDLC_FMU_STEP;
    return MDLC_OK;
}

int mdlc_fmu_terminate(mdlc_fmu *f, const char *fn)
{
    if (mdlc_fmu_allowed(f, fn, MDLC_FMU_EVENT | MDLC_FMU_CONT | MDLC_FMU_STEP) != MDLC_OK)
        return MDLC_ERROR;
    if (refresh(f) >= MDLC_ERROR) /* the final values stay readable */
        return MDLC_ERROR;
    drop_solver(f);
    f->mode = MDLC_FMU_TERMINATED;
    return MDLC_OK;
}

/* ---------------------------------------------------------------- values */

int mdlc_fmu_check_array(mdlc_fmu *f, const char *fn, const void *refs, size_t n_refs,
                         const void *values, size_t n_values)
{
    if (n_refs > 0 && refs == NULL)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: the value reference array is NULL", fn);
    if (n_values > 0 && values == NULL)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: the value array is NULL", fn);
    return MDLC_OK;
}

static const char *type_name(int type)
{
    return type == MDLC_FMU_INTEGER ? "an Integer" : type == MDLC_FMU_BOOLEAN ? "a Boolean"
                                                                              : "a Real";
}

static const char *ref_name(const mdlc_fmu *f, unsigned vr)
{
    const mdlc_model *m = f->model;
    if (vr < (unsigned)m->n_vars)
        return m->vars[vr].name;
    if (vr < (unsigned)(m->n_vars + m->n_params))
        return m->params[vr - (unsigned)m->n_vars].name;
    return "time";
}

/* MDLC_OK when vr names an exposed variable of `type` (time counts as Real) */
static int check_ref(mdlc_fmu *f, const char *fn, unsigned vr, int type)
{
    const mdlc_fmu_info *info = f->info;
    if (f->time_ref && vr >= (unsigned)info->n_refs &&
        vr <= (unsigned)(info->n_refs + mdlc_fmu_n_event_indicators(f))) { /* time, indicators */
        if (type != MDLC_FMU_REAL)
            return mdlc_fmu_fail(f, MDLC_ERROR, "%s: value reference %u (%s) is a Real, not %s",
                                 fn, vr, vr == (unsigned)info->n_refs ? "time" : "an event indicator",
                                 type_name(type));
        return MDLC_OK;
    }
    if (vr >= (unsigned)info->n_refs || info->access[vr] == MDLC_FMU_HIDDEN)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: unknown value reference %u", fn, vr);
    if (info->type[vr] != type)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: value reference %u ('%s') is %s, not %s", fn, vr,
                             ref_name(f, vr), type_name(info->type[vr]), type_name(type));
    return MDLC_OK;
}

int mdlc_fmu_prepare_get(mdlc_fmu *f, const char *fn)
{
    if (mdlc_fmu_allowed(f, fn,
                         MDLC_FMU_INIT | MDLC_FMU_EVENT | MDLC_FMU_CONT | MDLC_FMU_STEP |
                             MDLC_FMU_TERMINATED | MDLC_FMU_ERROR) != MDLC_OK)
        return MDLC_ERROR;
    return refresh(f);
}

/* An indicator exactly 0 takes the side its relation's held value belongs to (see
 * mdlc_fmu_info.n_sides): a root the importer locates then lies strictly across. */
static void keep_sides(const mdlc_fmu *f, double *z, int n)
{
    const mdlc_fmu_info *info = f->info;
    int k;
    for (k = 0; k < n && k < info->n_sides; k++) {
        int slot = info->indicator_memory[k], side = info->indicator_true_side[k];
        if (z[k] != 0.0 || side == 0 || slot < 0 || slot >= work_size(f->model))
            continue;
        z[k] = (f->v[slot] != 0.0 ? side : -side) * DBL_MIN;
    }
}

/* z[k] at the current point (v is up to date after prepare_get) */
static int event_indicator(mdlc_fmu *f, const char *fn, unsigned k, double *value)
{
    int st, n = mdlc_fmu_n_event_indicators(f);
    if (f->z == NULL && (f->z = (double *)calloc((size_t)n + 1, sizeof(double))) == NULL)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: out of memory", fn);
    model_begin(f);
    st = f->model->zero_crossings(f->t, f->x, f->p, f->v, f->z);
    model_end();
    if (st >= MDLC_DISCARD)
        return mdlc_fmu_fail(f, st, "%s: the event indicators failed at t=%.15g", fn, f->t);
    keep_sides(f, f->z, n);
    *value = f->z[k];
    return MDLC_OK;
}

int mdlc_fmu_get_value(mdlc_fmu *f, const char *fn, unsigned vr, int type, double *value)
{
    const mdlc_model *m = f->model;
    if (check_ref(f, fn, vr, type) != MDLC_OK)
        return MDLC_ERROR;
    if (f->time_ref && vr == (unsigned)f->info->n_refs)
        *value = f->t;
    else if (f->time_ref && vr > (unsigned)f->info->n_refs) /* FMI 3 event indicator */
        return event_indicator(f, fn, vr - (unsigned)f->info->n_refs - 1, value);
    else if (vr < (unsigned)m->n_vars)
        *value = f->v[vr];
    else
        *value = f->p[vr - (unsigned)m->n_vars];
    return MDLC_OK;
}

int mdlc_fmu_prepare_set(mdlc_fmu *f, const char *fn)
{
    /* only start values and parameters exist (no inputs), so only before initialization ends */
    return mdlc_fmu_allowed(f, fn, MDLC_FMU_INSTANTIATED | MDLC_FMU_INIT);
}

int mdlc_fmu_set_value(mdlc_fmu *f, const char *fn, unsigned vr, int type, double value)
{
    const mdlc_model *m = f->model;
    if (check_ref(f, fn, vr, type) != MDLC_OK)
        return MDLC_ERROR;
    if (vr >= (unsigned)f->info->n_refs || f->info->access[vr] != MDLC_FMU_START)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: '%s' (value reference %u) cannot be set%s", fn,
                             ref_name(f, vr), vr,
                             vr < (unsigned)m->n_vars ? " (it is calculated)"
                                                      : " (a computed, structural or constant"
                                                        " parameter)");
    if (!(f->mode & (MDLC_FMU_INSTANTIATED | MDLC_FMU_INIT)))
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: '%s' can only be set before initialization ends",
                             fn, ref_name(f, vr));
    if (!isfinite(value)) /* NaN or inf would only come back as NaN derivatives */
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: '%s' (value reference %u) cannot be set to %g:"
                             " only finite values are accepted", fn, ref_name(f, vr), vr, value);
    if (type == MDLC_FMU_BOOLEAN)
        value = value != 0.0 ? 1.0 : 0.0;
    if (vr < (unsigned)m->n_vars) {
        int k = f->state_of_var[vr];
        if (k < 0)
            return mdlc_fmu_fail(f, MDLC_ERROR, "%s: '%s' cannot be set", fn, ref_name(f, vr));
        f->x_start[k] = value;
        f->x_start_set[k] = 1;
    } else {
        f->p[vr - (unsigned)m->n_vars] = value;
    }
    f->init_stale = 1;
    return MDLC_OK;
}

/* ---------------------------------------------------------------- model exchange */

static int check_count(mdlc_fmu *f, const char *fn, const void *array, size_t n, size_t expected,
                       const char *what)
{
    if (n != expected)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: %lu %s given, the model has %lu", fn,
                             (unsigned long)n, what, (unsigned long)expected);
    if (n > 0 && array == NULL)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: the array is NULL", fn);
    return MDLC_OK;
}

int mdlc_fmu_set_time(mdlc_fmu *f, const char *fn, double t)
{
    if (mdlc_fmu_allowed(f, fn, MDLC_FMU_EVENT | MDLC_FMU_CONT) != MDLC_OK)
        return MDLC_ERROR;
    if (!isfinite(t))
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: the time is not finite", fn);
    if (t != f->t) {
        f->t = t;
        f->values_stale = 1;
        f->event_done = 0;
    }
    return MDLC_OK;
}

int mdlc_fmu_set_states(mdlc_fmu *f, const char *fn, const double *x, size_t n)
{
    const mdlc_model *m = f->model;
    int k;
    if (mdlc_fmu_allowed(f, fn, MDLC_FMU_EVENT | MDLC_FMU_CONT) != MDLC_OK ||
        check_count(f, fn, x, n, (size_t)m->n_states, "states") != MDLC_OK)
        return MDLC_ERROR;
    for (k = 0; k < m->n_states; k++) /* all checked before any is taken */
        if (!isfinite(x[k]))
            return mdlc_fmu_fail(f, MDLC_ERROR, "%s: state %d ('%s') is %g: only finite values"
                                 " are accepted", fn, k, m->vars[m->state_var_index[k]].name,
                                 x[k]);
    for (k = 0; k < m->n_states; k++)
        if (f->x[k] != x[k]) {
            f->x[k] = x[k];
            f->values_stale = 1;
            f->event_done = 0;
        }
    return MDLC_OK;
}

int mdlc_fmu_get_states(mdlc_fmu *f, const char *fn, double *x, size_t n)
{
    const mdlc_model *m = f->model;
    if (mdlc_fmu_allowed(f, fn, MDLC_FMU_INIT | MDLC_FMU_EVENT | MDLC_FMU_CONT |
                                    MDLC_FMU_STEP | MDLC_FMU_TERMINATED | MDLC_FMU_ERROR) != MDLC_OK ||
        check_count(f, fn, x, n, (size_t)m->n_states, "states") != MDLC_OK)
        return MDLC_ERROR;
    if ((f->mode & MDLC_FMU_INIT) && refresh(f) != MDLC_OK)
        return MDLC_ERROR;
    if (n > 0)
        memcpy(x, f->x, n * sizeof *x);
    return MDLC_OK;
}

int mdlc_fmu_get_derivatives(mdlc_fmu *f, const char *fn, double *dx, size_t n)
{
    const mdlc_model *m = f->model;
    int st;
    if (mdlc_fmu_allowed(f, fn, MDLC_FMU_INIT | MDLC_FMU_EVENT | MDLC_FMU_CONT |
                                    MDLC_FMU_STEP | MDLC_FMU_TERMINATED | MDLC_FMU_ERROR) != MDLC_OK ||
        check_count(f, fn, dx, n, (size_t)m->n_states, "derivatives") != MDLC_OK)
        return MDLC_ERROR;
    st = refresh(f);
    if (st != MDLC_OK)
        return st;
    if (n > 0)
        memcpy(dx, f->dx, n * sizeof *dx);
    return MDLC_OK;
}

int mdlc_fmu_get_nominals(mdlc_fmu *f, const char *fn, double *nominal, size_t n)
{
    const mdlc_model *m = f->model;
    int k;
    if (mdlc_fmu_allowed(f, fn, MDLC_FMU_ANY_MODE) != MDLC_OK ||
        check_count(f, fn, nominal, n, (size_t)m->n_states, "nominals") != MDLC_OK)
        return MDLC_ERROR;
    for (k = 0; k < m->n_states; k++)
        nominal[k] = f->info->state_nominal[k];
    return MDLC_OK;
}

int mdlc_fmu_get_event_indicators(mdlc_fmu *f, const char *fn, double *z, size_t n)
{
    const mdlc_model *m = f->model;
    int st;
    if (mdlc_fmu_allowed(f, fn, MDLC_FMU_INIT | MDLC_FMU_EVENT | MDLC_FMU_CONT |
                                    MDLC_FMU_TERMINATED | MDLC_FMU_ERROR) != MDLC_OK ||
        check_count(f, fn, z, n, (size_t)mdlc_fmu_n_event_indicators(f), "event indicators") !=
            MDLC_OK)
        return MDLC_ERROR;
    if (n == 0)
        return MDLC_OK;
    st = refresh(f);
    if (st != MDLC_OK)
        return st;
    model_begin(f);
    st = m->zero_crossings(f->t, f->x, f->p, f->v, z);
    model_end();
    if (st >= MDLC_DISCARD)
        return mdlc_fmu_fail(f, st, "%s: the event indicators failed at t=%.15g", fn, f->t);
    keep_sides(f, z, (int)n);
    return MDLC_OK;
}

static int next_time_event(const mdlc_fmu *f, double after, double *t_event)
{
    if (f->model->next_time_event == NULL)
        return 0;
    return f->model->next_time_event(after, f->p, t_event);
}

int mdlc_fmu_update_discrete(mdlc_fmu *f, const char *fn, int *again, int *terminate,
                             int *nominals_changed, int *values_changed, int *next_defined,
                             double *next_time)
{
    double te = 0.0;
    int flags = 0;
    if (mdlc_fmu_allowed(f, fn, MDLC_FMU_EVENT) != MDLC_OK)
        return MDLC_ERROR;
    /* once per event: the initialization event ran at ExitInitializationMode, and the
     * event iteration settles in one call (a second one would fire sample() again) */
    if (!f->event_done) {
        if (handle_event(f, 0) != MDLC_OK)
            return MDLC_ERROR;
        flags = f->event_flags;
    }
    *again = 0;
    *terminate = f->model_terminated;
    *nominals_changed = 0;
    *values_changed = (flags & MDLC_EVENT_STATES_CHANGED) != 0;
    *next_defined = next_time_event(f, f->t, &te);
    *next_time = *next_defined ? te : 0.0;
    return MDLC_OK;
}

/* The first event indicator whose zero crossing lies strictly on the other side than its
 * relation's held value, or -1. The importer's root finder cannot see such a crossing
 * (it happened before the integration started, e.g. a Newton solution at the start that
 * is a round-off away from where the initialization put it), so it becomes a step event. */
static int pending_relation(mdlc_fmu *f)
{
    const mdlc_fmu_info *info = f->info;
    int k, st, n = mdlc_fmu_n_event_indicators(f);
    if (n == 0 || info->n_sides == 0)
        return -1;
    if (f->z == NULL && (f->z = (double *)calloc((size_t)n + 1, sizeof(double))) == NULL)
        return -1;
    model_begin(f);
    st = f->model->zero_crossings(f->t, f->x, f->p, f->v, f->z);
    model_end();
    if (st >= MDLC_DISCARD)
        return -1; /* the next call of the importer reports it */
    for (k = 0; k < n && k < info->n_sides; k++) {
        int slot = info->indicator_memory[k], side = info->indicator_true_side[k];
        if (side == 0 || slot < 0 || slot >= work_size(f->model))
            continue;
        if (f->z[k] * (f->v[slot] != 0.0 ? side : -side) < 0.0)
            return k;
    }
    return -1;
}

int mdlc_fmu_completed_step(mdlc_fmu *f, const char *fn, int *enter_event, int *terminate)
{
    int k, st;
    if (mdlc_fmu_allowed(f, fn, MDLC_FMU_CONT) != MDLC_OK)
        return MDLC_ERROR;
    *enter_event = 0;
    *terminate = 0;
    st = refresh(f);
    if (st != MDLC_OK)
        return st;
    /* relations change at zero crossings; one the root finder could not see is due now */
    k = pending_relation(f);
    if (k >= 0) {
        *enter_event = 1;
        mdlc_fmu_log(f, MDLC_OK, MDLC_LOG_EVENTS, "%s: the relation %s switched unseen by the"
                     " root finder: step event at t=%.15g", fn,
                     f->model->zero_crossing_text ? f->model->zero_crossing_text[k] : "?", f->t);
    }
    if (f->model->check_assertions) {
        model_begin(f);
        st = f->model->check_assertions(f->t, f->p, f->v);
        model_end();
        if (st >= MDLC_ERROR)
            return mdlc_fmu_fail(f, MDLC_ERROR, "%s: an assertion failed at t=%.15g", fn, f->t);
    }
    return MDLC_OK;
}

/* ---------------------------------------------------------------- co-simulation */

/* The simulator's default method (mdlc_sim_default_options: auto, bdf when the model
 * is stiff from the start to the stop time, else dopri5 switching to bdf when it turns
 * out stiff), so a DoStep grid equal to the simulator's output grid reproduces the
 * simulator's CSV. */
static int start_solver(mdlc_fmu *f)
{
    mdlc_sim_options o;
    int st;
    if (f->solver_ready)
        return MDLC_OK;
    mdlc_sim_default_options(f->model, &o);
    model_begin(f);
    st = mdlc_solver_init(&f->solver, o.solver, f->model, f->p, f->x, f->v, f->t, f->resume_h,
                          f->tolerance);
    /* stiff over the run from the first DoStep on: bdf at once (as the simulator);
     * not again when an event restarts the integrator */
    f->solver.t_end = f->stop_time;
    f->solver.start_checked = f->stiff_checked;
    f->stiff_checked = 1;
    if (st == MDLC_OK) /* the event search starts here too */
        st = mdlc_events_start(&f->events, f->t);
    model_end();
    f->resume_h = 0.0;
    if (st != MDLC_OK) {
        mdlc_solver_free(&f->solver);
        return mdlc_fmu_fail(f, MDLC_ERROR, "the integrator could not start at t=%.15g", f->t);
    }
    f->solver_ready = 1;
    return MDLC_OK;
}

int mdlc_fmu_do_step(mdlc_fmu *f, const char *fn, double t0, double h)
{
    double slack, target;
    if (mdlc_fmu_allowed(f, fn, MDLC_FMU_STEP) != MDLC_OK)
        return MDLC_ERROR;
    slack = 1e-9 * fmax(1.0, fabs(f->t));
    if (!isfinite(t0) || !isfinite(h) || h < 0)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: bad communication point %g or step size %g", fn,
                             t0, h);
    if (fabs(t0 - f->t) > slack)
        return mdlc_fmu_fail(f, MDLC_ERROR,
                             "%s: the communication point %.15g is not the FMU's time %.15g", fn,
                             t0, f->t);
    target = t0 + h;
    if (f->stop_defined && target > f->stop_time + slack)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: the step to %.15g goes past the stop time %.15g",
                             fn, target, f->stop_time);
    if (f->model_terminated)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: the model called terminate() at t=%.15g", fn,
                             f->t);
    f->t = t0;
    if (h == 0.0)
        return MDLC_OK;
    if (start_solver(f) != MDLC_OK)
        return MDLC_ERROR;
    f->solver.t = t0;
    while (f->solver.t < target) {
        int found = 0, flags = 0, st;
        model_begin(f);
        st = mdlc_events_advance(&f->events, &f->solver, target, &found);
        if (st == MDLC_OK && found)
            st = mdlc_events_handle(&f->events, f->solver.t, 0, &flags);
        model_end();
        f->t = f->solver.t;
        f->values_stale = 1;
        if (st != MDLC_OK) {
            f->last_successful_time = f->t;
            return mdlc_fmu_fail(f, MDLC_ERROR, "%s: the integration from t=%.15g to %.15g failed"
                                 " at t=%.15g", fn, t0, target, f->t);
        }
        if (!found)
            continue;
        mdlc_fmu_log(f, MDLC_OK, MDLC_LOG_EVENTS, "%s event at t=%.15g%s",
                     found & MDLC_FOUND_STATE_EVENT ? "state" : "time", f->t,
                     flags & MDLC_EVENT_STATES_CHANGED ? " (states re-initialized)" : "");
        drop_solver(f); /* discontinuity: restart the integrator (FSAL, step size) */
        f->resume_h = 0.0;
        if (flags & MDLC_EVENT_TERMINATE) {
            f->model_terminated = 1;
            f->last_successful_time = f->t;
            mdlc_fmu_log(f, MDLC_OK, MDLC_LOG_EVENTS, "%s: the model called terminate() at "
                         "t=%.15g", fn, f->t);
            return MDLC_OK;
        }
        if (start_solver(f) != MDLC_OK)
            return MDLC_ERROR;
    }
    f->t = target;
    f->last_successful_time = target;
    return MDLC_OK;
}

/* ---------------------------------------------------------------- derivatives */

int mdlc_fmu_directional(mdlc_fmu *f, const char *fn, const unsigned *unknowns, size_t n_unknowns,
                         const unsigned *knowns, size_t n_knowns, const double *seed,
                         double *sensitivity, int adjoint)
{
    const mdlc_model *m = f->model;
    size_t a, b, n = (size_t)m->n_states;
    int st;
    if (mdlc_fmu_allowed(f, fn, MDLC_FMU_INIT | MDLC_FMU_EVENT | MDLC_FMU_CONT | MDLC_FMU_STEP |
                                    MDLC_FMU_TERMINATED) != MDLC_OK)
        return MDLC_ERROR;
    if (!f->info->directional_derivatives || m->jacobian == NULL)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: this FMU provides no directional derivatives"
                             " (the model has no analytic Jacobian)", fn);
    if ((n_unknowns > 0 && unknowns == NULL) || (n_knowns > 0 && knowns == NULL) ||
        ((adjoint ? n_unknowns : n_knowns) > 0 && seed == NULL) ||
        ((adjoint ? n_knowns : n_unknowns) > 0 && sensitivity == NULL))
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: an array argument is NULL", fn);
    for (a = 0; a < n_unknowns; a++)
        if (unknowns[a] >= (unsigned)m->n_vars || f->der_of_var[unknowns[a]] < 0 ||
            f->info->access[unknowns[a]] == MDLC_FMU_HIDDEN)
            return mdlc_fmu_fail(f, MDLC_ERROR, "%s: unknown %u is not a state derivative (only"
                                 " d der(x) / d x is available)", fn, unknowns[a]);
    for (b = 0; b < n_knowns; b++)
        if (knowns[b] >= (unsigned)m->n_vars || f->state_of_var[knowns[b]] < 0 ||
            f->info->access[knowns[b]] == MDLC_FMU_HIDDEN)
            return mdlc_fmu_fail(f, MDLC_ERROR, "%s: known %u is not a continuous state", fn,
                                 knowns[b]);
    if (n_unknowns == 0 || n_knowns == 0) {
        if (adjoint)
            for (b = 0; b < n_knowns; b++)
                sensitivity[b] = 0.0;
        return MDLC_OK;
    }
    if (refresh(f) != MDLC_OK)
        return MDLC_ERROR;
    if (f->jac == NULL) {
        f->jac = (double *)calloc(n * n, sizeof(double));
        if (f->jac == NULL)
            return mdlc_fmu_fail(f, MDLC_ERROR, "%s: out of memory", fn);
    }
    model_begin(f);
    st = m->jacobian(f->t, f->x, f->p, f->v, f->jac);
    model_end();
    if (st >= MDLC_DISCARD)
        return mdlc_fmu_fail(f, st == MDLC_DISCARD ? MDLC_DISCARD : MDLC_ERROR,
                             "%s: the Jacobian failed at t=%.15g", fn, f->t);
    if (!adjoint) {
        for (a = 0; a < n_unknowns; a++) {
            size_t i = (size_t)f->der_of_var[unknowns[a]];
            double sum = 0.0;
            for (b = 0; b < n_knowns; b++)
                sum += f->jac[i * n + (size_t)f->state_of_var[knowns[b]]] * seed[b];
            sensitivity[a] = sum;
        }
    } else {
        for (b = 0; b < n_knowns; b++) {
            size_t j = (size_t)f->state_of_var[knowns[b]];
            double sum = 0.0;
            for (a = 0; a < n_unknowns; a++)
                sum += seed[a] * f->jac[(size_t)f->der_of_var[unknowns[a]] * n + j];
            sensitivity[b] = sum;
        }
    }
    return MDLC_OK;
}

/* ---------------------------------------------------------------- FMU states */

/* The snapshot: a header, then p, x, dx, v, x_start (doubles) and x_start_set (bytes),
 * then a 64-bit FNV-1a checksum of everything before it. The same bytes are the
 * serialized form; a state whose version is not this one's, or whose checksum does
 * not match (a byte damaged in a file or in memory), is refused. */
#define SNAPSHOT_VERSION 2u /* 1: no version field, no checksum */
typedef struct {
    char magic[8];
    unsigned version;
    char token[64];
    int n_states, n_vars, n_params, cosim;
    unsigned mode;
    int stop_defined, values_stale, init_stale, event_mode_used, event_done, model_terminated;
    double t, start_time, stop_time, tolerance, last_successful_time;
    double solver_h; /* the integrator's next step size (0: none running) */
} snapshot_header;

typedef struct {
    size_t size; /* of bytes[] */
    unsigned char bytes[1];
} snapshot;

static const char SNAPSHOT_MAGIC[8] = {'m', 'd', 'l', 'c', 'F', 'M', 'U', 'S'};

#define CHECKSUM_SIZE 8

static size_t snapshot_size(const mdlc_model *m)
{
    return sizeof(snapshot_header) +
           sizeof(double) * (size_t)(m->n_params + 3 * m->n_states + work_size(m)) +
           (size_t)m->n_states + CHECKSUM_SIZE;
}

/* FNV-1a (64 bits) of bytes[0..n), as 8 bytes, least significant first */
static void checksum(const unsigned char *bytes, size_t n, unsigned char out[CHECKSUM_SIZE])
{
    unsigned long long h = 0xcbf29ce484222325ULL;
    size_t i;
    for (i = 0; i < n; i++) {
        h ^= bytes[i];
        h *= 0x100000001b3ULL;
    }
    for (i = 0; i < CHECKSUM_SIZE; i++)
        out[i] = (unsigned char)(h >> (8 * i));
}

static snapshot *snapshot_new(mdlc_fmu *f, size_t size)
{
    snapshot *s = (snapshot *)f->alloc(1, offsetof(snapshot, bytes) + size);
    if (s != NULL)
        s->size = size;
    return s;
}

static unsigned char *put(unsigned char *out, const void *data, size_t n)
{
    if (n > 0)
        memcpy(out, data, n);
    return out + n;
}

static const unsigned char *get(const unsigned char *in, void *data, size_t n)
{
    if (n > 0)
        memcpy(data, in, n);
    return in + n;
}

static void snapshot_fill(const mdlc_fmu *f, snapshot *s)
{
    const mdlc_model *m = f->model;
    snapshot_header h;
    unsigned char *out = s->bytes;
    memset(&h, 0, sizeof h);
    memcpy(h.magic, SNAPSHOT_MAGIC, sizeof h.magic);
    h.version = SNAPSHOT_VERSION;
    strncpy(h.token, m->guid, sizeof h.token - 1);
    h.n_states = m->n_states;
    h.n_vars = m->n_vars;
    h.n_params = m->n_params;
    h.cosim = f->cosim;
    h.mode = f->mode;
    h.stop_defined = f->stop_defined;
    h.values_stale = f->values_stale;
    h.init_stale = f->init_stale;
    h.event_mode_used = f->event_mode_used;
    h.event_done = f->event_done;
    h.model_terminated = f->model_terminated;
    h.t = f->t;
    h.start_time = f->start_time;
    h.stop_time = f->stop_time;
    h.tolerance = f->tolerance;
    h.last_successful_time = f->last_successful_time;
    h.solver_h = f->solver_ready ? f->solver.h : f->resume_h;
    out = put(out, &h, sizeof h);
    out = put(out, f->p, sizeof(double) * (size_t)m->n_params);
    out = put(out, f->x, sizeof(double) * (size_t)m->n_states);
    out = put(out, f->dx, sizeof(double) * (size_t)m->n_states);
    out = put(out, f->v, sizeof(double) * (size_t)work_size(m));
    out = put(out, f->x_start, sizeof(double) * (size_t)m->n_states);
    out = put(out, f->x_start_set, (size_t)m->n_states);
    checksum(s->bytes, (size_t)(out - s->bytes), out);
}

/* MDLC_OK when bytes[0..size) is a snapshot of this model for this kind of instance */
static int snapshot_check(mdlc_fmu *f, const char *fn, const unsigned char *bytes, size_t size)
{
    const mdlc_model *m = f->model;
    snapshot_header h;
    unsigned char sum[CHECKSUM_SIZE];
    if (size != snapshot_size(m))
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: an FMU state of %lu bytes is not one of this"
                             " FMU (%lu bytes)", fn, (unsigned long)size,
                             (unsigned long)snapshot_size(m));
    memcpy(&h, bytes, sizeof h);
    h.token[sizeof h.token - 1] = '\0';
    if (memcmp(h.magic, SNAPSHOT_MAGIC, sizeof h.magic) != 0)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: the bytes are not an FMU state of an mdlc FMU",
                             fn);
    checksum(bytes, size - CHECKSUM_SIZE, sum);
    if (memcmp(sum, bytes + size - CHECKSUM_SIZE, CHECKSUM_SIZE) != 0)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: the FMU state is damaged (its checksum does not"
                             " match its contents)", fn);
    if (h.version != SNAPSHOT_VERSION)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: the FMU state has format version %u, this FMU"
                             " reads version %u", fn, h.version, SNAPSHOT_VERSION);
    if (strcmp(h.token, m->guid) != 0 ||
        h.n_states != m->n_states || h.n_vars != m->n_vars || h.n_params != m->n_params)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: the FMU state belongs to another model", fn);
    if (h.cosim != f->cosim)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: the FMU state belongs to a %s instance", fn,
                             h.cosim ? "co-simulation" : "model-exchange");
    return MDLC_OK;
}

int mdlc_fmu_get_fmu_state(mdlc_fmu *f, const char *fn, void **state)
{
    size_t size = snapshot_size(f->model);
    snapshot *s;
    if (mdlc_fmu_allowed(f, fn, MDLC_FMU_ANY_MODE) != MDLC_OK)
        return MDLC_ERROR;
    if (state == NULL)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: the FMU state pointer is NULL", fn);
    s = (snapshot *)*state;
    if (s == NULL) {
        s = snapshot_new(f, size);
        if (s == NULL)
            return mdlc_fmu_fail(f, MDLC_ERROR, "%s: out of memory", fn);
    } else if (s->size != size) {
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: the FMU state to overwrite is not one of this FMU",
                             fn);
    }
    snapshot_fill(f, s);
    *state = s;
    /* restart the running integrator here with the step size it had, exactly as a
     * restore of this state will: then the live run and every restored copy continue
     * identically (bit for bit) */
    if (f->solver_ready) {
        f->resume_h = f->solver.h;
        drop_solver(f);
    }
    return MDLC_OK;
}

int mdlc_fmu_set_fmu_state(mdlc_fmu *f, const char *fn, const void *state)
{
    const mdlc_model *m = f->model;
    const snapshot *s = (const snapshot *)state;
    const unsigned char *in;
    snapshot_header h;
    if (mdlc_fmu_allowed(f, fn, MDLC_FMU_ANY_MODE) != MDLC_OK)
        return MDLC_ERROR;
    if (s == NULL)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: the FMU state is NULL", fn);
    if (snapshot_check(f, fn, s->bytes, s->size) != MDLC_OK)
        return MDLC_ERROR;
    in = get(s->bytes, &h, sizeof h);
    in = get(in, f->p, sizeof(double) * (size_t)m->n_params);
    in = get(in, f->x, sizeof(double) * (size_t)m->n_states);
    in = get(in, f->dx, sizeof(double) * (size_t)m->n_states);
    in = get(in, f->v, sizeof(double) * (size_t)work_size(m));
    in = get(in, f->x_start, sizeof(double) * (size_t)m->n_states);
    get(in, f->x_start_set, (size_t)m->n_states);
    f->mode = h.mode;
    f->stop_defined = h.stop_defined;
    f->values_stale = h.values_stale;
    f->init_stale = h.init_stale;
    f->event_mode_used = h.event_mode_used;
    f->event_done = h.event_done;
    f->model_terminated = h.model_terminated;
    f->t = h.t;
    f->start_time = h.start_time;
    f->stop_time = h.stop_time;
    f->tolerance = h.tolerance;
    f->last_successful_time = h.last_successful_time;
    /* the integrator restarts from the restored (t, x) with the step size it had: the
     * continuation is the one the saved instance would have computed */
    drop_solver(f);
    f->resume_h = h.solver_h;
    f->event_cached = 0; /* a determinism aid only: evaluate afresh */
    return MDLC_OK;
}

int mdlc_fmu_free_fmu_state(mdlc_fmu *f, const char *fn, void **state)
{
    if (state == NULL)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: the FMU state pointer is NULL", fn);
    if (*state != NULL)
        f->release(*state);
    *state = NULL;
    return MDLC_OK;
}

int mdlc_fmu_state_size(mdlc_fmu *f, const char *fn, const void *state, size_t *size)
{
    const snapshot *s = (const snapshot *)state;
    if (s == NULL || size == NULL)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: NULL argument", fn);
    *size = s->size;
    return MDLC_OK;
}

int mdlc_fmu_serialize(mdlc_fmu *f, const char *fn, const void *state, unsigned char *bytes,
                       size_t size)
{
    const snapshot *s = (const snapshot *)state;
    if (s == NULL || bytes == NULL)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: NULL argument", fn);
    if (size < s->size)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: the buffer has %lu bytes, the state needs %lu",
                             fn, (unsigned long)size, (unsigned long)s->size);
    memcpy(bytes, s->bytes, s->size);
    return MDLC_OK;
}

int mdlc_fmu_deserialize(mdlc_fmu *f, const char *fn, const unsigned char *bytes, size_t size,
                         void **state)
{
    snapshot *s;
    if (bytes == NULL || state == NULL)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: NULL argument", fn);
    if (snapshot_check(f, fn, bytes, size) != MDLC_OK)
        return MDLC_ERROR;
    s = (snapshot *)*state;
    if (s != NULL && s->size != size)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: the FMU state to overwrite is not one of this FMU",
                             fn);
    if (s == NULL) {
        s = snapshot_new(f, size);
        if (s == NULL)
            return mdlc_fmu_fail(f, MDLC_ERROR, "%s: out of memory", fn);
    }
    memcpy(s->bytes, bytes, size);
    *state = s;
    return MDLC_OK;
}
