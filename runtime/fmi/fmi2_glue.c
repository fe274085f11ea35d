/*
 * fmi2_glue.c - the FMI 2.0 C API (model exchange and co-simulation) on top
 * of the FMU core (mdlc_fmu.h). Model-independent: compiled with a
 * generated model.c and fmu_model.c into <modelIdentifier>.so.
 *
 * Every function checks its instance pointer (NULL: fmi2Error, nothing can
 * be logged), its arguments and the instance's mode; failures are logged
 * through the importer's logger and return fmi2Error.
 */
#include <math.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "mdlc_fmu.h"

typedef struct {
    fmi2CallbackFunctions callbacks;
} glue2;

/* Logger adapter: the FMI 2 logger takes a printf format, so '%' is doubled. */
static void logger2(const mdlc_fmu *f, int status, const char *category, const char *message)
{
    const glue2 *g = (const glue2 *)f->glue;
    char text[4096];
    size_t i, k = 0;
    if (g == NULL || g->callbacks.logger == NULL)
        return;
    for (i = 0; message[i] != '\0' && k + 2 < sizeof text; i++) {
        if (message[i] == '%')
            text[k++] = '%';
        text[k++] = message[i];
    }
    text[k] = '\0';
    g->callbacks.logger(g->callbacks.componentEnvironment, f->name, (fmi2Status)status, category,
                        text);
}

#define INSTANCE(c)                                                                             \
    mdlc_fmu *f = (mdlc_fmu *)(c);                                                              \
    if (f == NULL || !mdlc_fmu_is_live(f)) /* NULL, freed or foreign: nothing to log to */    \
        return fmi2Error

static fmi2Status status2(int st) { return (fmi2Status)st; }

/* ---------------------------------------------------------------- common functions */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    INSTANCE(c);
    return status2(mdlc_fmu_set_debug_logging(f, loggingOn, nCategories, categories));
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    glue2 *g;
    mdlc_fmu *f;
    void *(*alloc)(size_t, size_t) = calloc;
    void (*release)(void *) = free;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL)
        return NULL; /* no logger to say why */
    if (functions->allocateMemory != NULL && functions->freeMemory != NULL) {
        alloc = functions->allocateMemory;
        release = functions->freeMemory;
    }
    g = (glue2 *)alloc(1, sizeof *g);
    if (g == NULL)
        return NULL;
    g->callbacks = *functions;
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
        mdlc_fmu probe;
        memset(&probe, 0, sizeof probe);
        probe.name = (char *)(instanceName ? instanceName : "?");
        probe.logger = logger2;
        probe.glue = g;
        probe.log_on[MDLC_LOG_ERROR] = 1;
        mdlc_fmu_fail(&probe, MDLC_ERROR, "fmi2Instantiate: unknown fmuType %d", (int)fmuType);
        release(g);
        return NULL;
    }
    f = mdlc_fmu_new(instanceName, fmuType == fmi2CoSimulation, fmuGUID, alloc, release, logger2, g,
                     loggingOn);
    if (f == NULL) {
        release(g);
        return NULL;
    }
    return f;
}

void fmi2FreeInstance(fmi2Component c)
{
    mdlc_fmu *f = (mdlc_fmu *)c;
    void *g;
    void (*release)(void *);
    if (f == NULL || !mdlc_fmu_is_live(f)) /* a second free, or not an instance: nothing to do */
        return;
    g = f->glue;
    release = f->release;
    mdlc_fmu_free(f);
    release(g);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    INSTANCE(c);
    return status2(mdlc_fmu_setup(f, "fmi2SetupExperiment", toleranceDefined, tolerance, startTime,
                                  stopTimeDefined, stopTime));
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    INSTANCE(c);
    return status2(mdlc_fmu_enter_init(f, "fmi2EnterInitializationMode"));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    INSTANCE(c);
    return status2(mdlc_fmu_exit_init(f, "fmi2ExitInitializationMode"));
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    INSTANCE(c);
    return status2(mdlc_fmu_terminate(f, "fmi2Terminate"));
}

fmi2Status fmi2Reset(fmi2Component c)
{
    INSTANCE(c);
    return status2(mdlc_fmu_reset(f));
}

/* ---------------------------------------------------------------- values */

static int to_int(double v)
{
    if (!(v > (double)INT_MIN))
        return INT_MIN;
    if (!(v < (double)INT_MAX))
        return INT_MAX;
    return (int)floor(v + 0.5);
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    static const char fn[] = "fmi2GetReal";
    size_t i;
    int st;
    INSTANCE(c);
    if (mdlc_fmu_check_array(f, fn, vr, nvr, value, nvr) != MDLC_OK)
        return fmi2Error;
    if ((st = mdlc_fmu_prepare_get(f, fn)) != MDLC_OK)
        return status2(st);
    for (i = 0; i < nvr; i++)
        if (mdlc_fmu_get_value(f, fn, vr[i], MDLC_FMU_REAL, &value[i]) != MDLC_OK)
            return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    static const char fn[] = "fmi2GetInteger";
    size_t i;
    double d;
    int st;
    INSTANCE(c);
    if (mdlc_fmu_check_array(f, fn, vr, nvr, value, nvr) != MDLC_OK)
        return fmi2Error;
    if ((st = mdlc_fmu_prepare_get(f, fn)) != MDLC_OK)
        return status2(st);
    for (i = 0; i < nvr; i++) {
        if (mdlc_fmu_get_value(f, fn, vr[i], MDLC_FMU_INTEGER, &d) != MDLC_OK)
            return fmi2Error;
        value[i] = to_int(d);
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    static const char fn[] = "fmi2GetBoolean";
    size_t i;
    double d;
    int st;
    INSTANCE(c);
    if (mdlc_fmu_check_array(f, fn, vr, nvr, value, nvr) != MDLC_OK)
        return fmi2Error;
    if ((st = mdlc_fmu_prepare_get(f, fn)) != MDLC_OK)
        return status2(st);
    for (i = 0; i < nvr; i++) {
        if (mdlc_fmu_get_value(f, fn, vr[i], MDLC_FMU_BOOLEAN, &d) != MDLC_OK)
            return fmi2Error;
        value[i] = d != 0.0 ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    INSTANCE(c);
    if (mdlc_fmu_check_array(f, "fmi2GetString", vr, nvr, value, nvr) != MDLC_OK)
        return fmi2Error;
    if (nvr > 0)
        return status2(mdlc_fmu_fail(f, MDLC_ERROR, "fmi2GetString: unknown value reference %u"
                                     " (the model has no String variables)", vr[0]));
    return status2(mdlc_fmu_prepare_get(f, "fmi2GetString"));
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    static const char fn[] = "fmi2SetReal";
    size_t i;
    INSTANCE(c);
    if (mdlc_fmu_check_array(f, fn, vr, nvr, value, nvr) != MDLC_OK ||
        mdlc_fmu_prepare_set(f, fn) != MDLC_OK)
        return fmi2Error;
    for (i = 0; i < nvr; i++)
        if (mdlc_fmu_set_value(f, fn, vr[i], MDLC_FMU_REAL, value[i]) != MDLC_OK)
            return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    static const char fn[] = "fmi2SetInteger";
    size_t i;
    INSTANCE(c);
    if (mdlc_fmu_check_array(f, fn, vr, nvr, value, nvr) != MDLC_OK ||
        mdlc_fmu_prepare_set(f, fn) != MDLC_OK)
        return fmi2Error;
    for (i = 0; i < nvr; i++)
        if (mdlc_fmu_set_value(f, fn, vr[i], MDLC_FMU_INTEGER, (double)value[i]) != MDLC_OK)
            return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    static const char fn[] = "fmi2SetBoolean";
    size_t i;
    INSTANCE(c);
    if (mdlc_fmu_check_array(f, fn, vr, nvr, value, nvr) != MDLC_OK ||
        mdlc_fmu_prepare_set(f, fn) != MDLC_OK)
        return fmi2Error;
    for (i = 0; i < nvr; i++)
        if (mdlc_fmu_set_value(f, fn, vr[i], MDLC_FMU_BOOLEAN, value[i] ? 1.0 : 0.0) != MDLC_OK)
            return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    INSTANCE(c);
    if (mdlc_fmu_check_array(f, "fmi2SetString", vr, nvr, value, nvr) != MDLC_OK ||
        mdlc_fmu_prepare_set(f, "fmi2SetString") != MDLC_OK)
        return fmi2Error;
    if (nvr > 0)
        return status2(mdlc_fmu_fail(f, MDLC_ERROR, "fmi2SetString: unknown value reference %u"
                                     " (the model has no String variables)", vr[0]));
    return fmi2OK;
}

/* ---------------------------------------------------------------- FMU states */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    INSTANCE(c);
    return status2(mdlc_fmu_get_fmu_state(f, "fmi2GetFMUstate", FMUstate));
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    INSTANCE(c);
    return status2(mdlc_fmu_set_fmu_state(f, "fmi2SetFMUstate", FMUstate));
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    INSTANCE(c);
    return status2(mdlc_fmu_free_fmu_state(f, "fmi2FreeFMUstate", FMUstate));
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    INSTANCE(c);
    return status2(mdlc_fmu_state_size(f, "fmi2SerializedFMUstateSize", FMUstate, size));
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size)
{
    INSTANCE(c);
    return status2(mdlc_fmu_serialize(f, "fmi2SerializeFMUstate", FMUstate,
                                      (unsigned char *)serializedState, size));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    INSTANCE(c);
    return status2(mdlc_fmu_deserialize(f, "fmi2DeSerializeFMUstate",
                                        (const unsigned char *)serializedState, size, FMUstate));
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    INSTANCE(c);
    return status2(mdlc_fmu_directional(f, "fmi2GetDirectionalDerivative", vUnknown_ref, nUnknown,
                                        vKnown_ref, nKnown, dvKnown, dvUnknown, 0));
}

/* ---------------------------------------------------------------- model exchange */

fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    INSTANCE(c);
    return status2(mdlc_fmu_enter_event_mode(f, "fmi2EnterEventMode"));
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *fmi2eventInfo)
{
    int again, terminate, nominals, values, defined, st;
    double next;
    INSTANCE(c);
    if (fmi2eventInfo == NULL)
        return status2(mdlc_fmu_fail(f, MDLC_ERROR, "fmi2NewDiscreteStates: eventInfo is NULL"));
    st = mdlc_fmu_update_discrete(f, "fmi2NewDiscreteStates", &again, &terminate, &nominals,
                                  &values, &defined, &next);
    if (st != MDLC_OK)
        return status2(st);
    fmi2eventInfo->newDiscreteStatesNeeded = again ? fmi2True : fmi2False;
    fmi2eventInfo->terminateSimulation = terminate ? fmi2True : fmi2False;
    fmi2eventInfo->nominalsOfContinuousStatesChanged = nominals ? fmi2True : fmi2False;
    fmi2eventInfo->valuesOfContinuousStatesChanged = values ? fmi2True : fmi2False;
    fmi2eventInfo->nextEventTimeDefined = defined ? fmi2True : fmi2False;
    fmi2eventInfo->nextEventTime = next;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    INSTANCE(c);
    return status2(mdlc_fmu_enter_continuous_mode(f, "fmi2EnterContinuousTimeMode"));
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    int enter, terminate, st;
    INSTANCE(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (enterEventMode == NULL || terminateSimulation == NULL)
        return status2(mdlc_fmu_fail(f, MDLC_ERROR, "fmi2CompletedIntegratorStep: NULL argument"));
    st = mdlc_fmu_completed_step(f, "fmi2CompletedIntegratorStep", &enter, &terminate);
    if (st != MDLC_OK)
        return status2(st);
    *enterEventMode = enter ? fmi2True : fmi2False;
    *terminateSimulation = terminate ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    INSTANCE(c);
    return status2(mdlc_fmu_set_time(f, "fmi2SetTime", time));
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    INSTANCE(c);
    return status2(mdlc_fmu_set_states(f, "fmi2SetContinuousStates", x, nx));
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    INSTANCE(c);
    return status2(mdlc_fmu_get_derivatives(f, "fmi2GetDerivatives", derivatives, nx));
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    INSTANCE(c);
    return status2(mdlc_fmu_get_event_indicators(f, "fmi2GetEventIndicators", eventIndicators, ni));
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    INSTANCE(c);
    return status2(mdlc_fmu_get_states(f, "fmi2GetContinuousStates", x, nx));
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    INSTANCE(c);
    return status2(mdlc_fmu_get_nominals(f, "fmi2GetNominalsOfContinuousStates", x_nominal, nx));
}

/* ---------------------------------------------------------------- co-simulation */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    INSTANCE(c);
    (void)order;
    (void)value;
    if (mdlc_fmu_check_array(f, "fmi2SetRealInputDerivatives", vr, nvr, vr, 0) != MDLC_OK)
        return fmi2Error;
    if (nvr > 0)
        return status2(mdlc_fmu_fail(f, MDLC_ERROR, "fmi2SetRealInputDerivatives: value reference"
                                     " %u is not an input (the model has no inputs)", vr[0]));
    return fmi2OK;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    INSTANCE(c);
    (void)order;
    (void)value;
    if (mdlc_fmu_check_array(f, "fmi2GetRealOutputDerivatives", vr, nvr, vr, 0) != MDLC_OK)
        return fmi2Error;
    if (nvr > 0)
        return status2(mdlc_fmu_fail(f, MDLC_ERROR, "fmi2GetRealOutputDerivatives: output"
                                     " derivatives are not provided (maxOutputDerivativeOrder"
                                     " is 0)"));
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    int st;
    INSTANCE(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    st = mdlc_fmu_do_step(f, "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
    /* terminate() inside the step: Discard, fmi2Terminated and fmi2LastSuccessfulTime tell */
    if (st == MDLC_OK && f->model_terminated)
        return fmi2Discard;
    return status2(st);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    INSTANCE(c);
    return status2(mdlc_fmu_fail(f, MDLC_ERROR, "fmi2CancelStep: steps are never asynchronous"));
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    INSTANCE(c);
    (void)s;
    if (value == NULL)
        return status2(mdlc_fmu_fail(f, MDLC_ERROR, "fmi2GetStatus: value is NULL"));
    /* only fmi2DoStepStatus is defined here, and only while a step is pending: never */
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    INSTANCE(c);
    if (value == NULL)
        return status2(mdlc_fmu_fail(f, MDLC_ERROR, "fmi2GetRealStatus: value is NULL"));
    if (s != fmi2LastSuccessfulTime)
        return fmi2Discard;
    *value = f->last_successful_time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    INSTANCE(c);
    (void)s;
    if (value == NULL)
        return status2(mdlc_fmu_fail(f, MDLC_ERROR, "fmi2GetIntegerStatus: value is NULL"));
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    INSTANCE(c);
    if (value == NULL)
        return status2(mdlc_fmu_fail(f, MDLC_ERROR, "fmi2GetBooleanStatus: value is NULL"));
    if (s != fmi2Terminated)
        return fmi2Discard;
    *value = f->model_terminated ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    INSTANCE(c);
    (void)s;
    if (value == NULL)
        return status2(mdlc_fmu_fail(f, MDLC_ERROR, "fmi2GetStringStatus: value is NULL"));
    return fmi2Discard;
}
