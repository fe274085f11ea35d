/*
 * fmi3_glue.c - the FMI 3.0 C API (model exchange and co-simulation) on top
 * of the FMU core (mdlc_fmu.h). Model-independent: compiled with a
 * generated model.c and fmu_model.c into <modelIdentifier>.so.
 *
 * Variables are scalars of type Float64, Int32 and Boolean; every other
 * type's getters and setters accept only empty requests. Scheduled
 * execution, clocks and configuration mode (structural parameters) are not
 * supported: those calls return fmi3Error with a logged message.
 */
#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "mdlc_fmu.h"

typedef struct {
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message;
} glue3;

static void logger3(const mdlc_fmu *f, int status, const char *category, const char *message)
{
    const glue3 *g = (const glue3 *)f->glue;
    if (g == NULL || g->log_message == NULL)
        return;
    g->log_message(g->environment, (fmi3Status)status, category, message);
}

#define INSTANCE(c)                                                                             \
    mdlc_fmu *f = (mdlc_fmu *)(c);                                                              \
    if (f == NULL || !mdlc_fmu_is_live(f)) /* NULL, freed or foreign: nothing to log to */    \
        return fmi3Error

static fmi3Status status3(int st) { return (fmi3Status)st; }

/* ---------------------------------------------------------------- common functions */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    INSTANCE(instance);
    return status3(mdlc_fmu_set_debug_logging(f, loggingOn, nCategories, categories));
}

static fmi3Instance instantiate(fmi3String instanceName, fmi3String instantiationToken, int cosim,
                                fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                fmi3LogMessageCallback logMessage, int event_mode_used)
{
    glue3 *g = (glue3 *)calloc(1, sizeof *g);
    mdlc_fmu *f;
    if (g == NULL)
        return NULL;
    g->environment = instanceEnvironment;
    g->log_message = logMessage;
    f = mdlc_fmu_new(instanceName, cosim, instantiationToken, calloc, free, logger3, g, loggingOn);
    if (f == NULL) {
        free(g);
        return NULL;
    }
    f->time_ref = 1;
    f->event_mode_used = event_mode_used;
    return f;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)resourcePath;
    (void)visible;
    return instantiate(instanceName, instantiationToken, 0, loggingOn, instanceEnvironment,
                       logMessage, 0);
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed; /* DoStep never returns early */
    (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    return instantiate(instanceName, instantiationToken, 1, loggingOn, instanceEnvironment,
                       logMessage, eventModeUsed ? 1 : 0);
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    if (logMessage != NULL)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution: this FMU does not support scheduled"
                   " execution");
    (void)instanceName;
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    mdlc_fmu *f = (mdlc_fmu *)instance;
    void *g;
    if (f == NULL || !mdlc_fmu_is_live(f)) /* a second free, or not an instance: nothing to do */
        return;
    g = f->glue;
    mdlc_fmu_free(f);
    free(g);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    static const char fn[] = "fmi3EnterInitializationMode";
    INSTANCE(instance);
    if (mdlc_fmu_setup(f, fn, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime) !=
        MDLC_OK)
        return fmi3Error;
    return status3(mdlc_fmu_enter_init(f, fn));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    INSTANCE(instance);
    return status3(mdlc_fmu_exit_init(f, "fmi3ExitInitializationMode"));
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    INSTANCE(instance);
    return status3(mdlc_fmu_enter_event_mode(f, "fmi3EnterEventMode"));
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    INSTANCE(instance);
    return status3(mdlc_fmu_terminate(f, "fmi3Terminate"));
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    INSTANCE(instance);
    return status3(mdlc_fmu_reset(f));
}

/* ---------------------------------------------------------------- values */

static int check_sizes(mdlc_fmu *f, const char *fn, const fmi3ValueReference *vr, size_t nvr,
                       const void *values, size_t n_values)
{
    if (mdlc_fmu_check_array(f, fn, vr, nvr, values, n_values) != MDLC_OK)
        return MDLC_ERROR;
    if (n_values != nvr)
        return mdlc_fmu_fail(f, MDLC_ERROR, "%s: %lu values for %lu value references (all"
                             " variables are scalars)", fn, (unsigned long)n_values,
                             (unsigned long)nvr);
    return MDLC_OK;
}

static fmi3Int32 to_int32(double v)
{
    if (!(v > (double)INT32_MIN))
        return INT32_MIN;
    if (!(v < (double)INT32_MAX))
        return INT32_MAX;
    return (fmi3Int32)floor(v + 0.5);
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    static const char fn[] = "fmi3GetFloat64";
    size_t i;
    int st;
    INSTANCE(instance);
    if (check_sizes(f, fn, valueReferences, nValueReferences, values, nValues) != MDLC_OK)
        return fmi3Error;
    if ((st = mdlc_fmu_prepare_get(f, fn)) != MDLC_OK)
        return status3(st);
    for (i = 0; i < nValueReferences; i++)
        if (mdlc_fmu_get_value(f, fn, valueReferences[i], MDLC_FMU_REAL, &values[i]) != MDLC_OK)
            return fmi3Error;
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Int32 values[], size_t nValues)
{
    static const char fn[] = "fmi3GetInt32";
    size_t i;
    double d;
    int st;
    INSTANCE(instance);
    if (check_sizes(f, fn, valueReferences, nValueReferences, values, nValues) != MDLC_OK)
        return fmi3Error;
    if ((st = mdlc_fmu_prepare_get(f, fn)) != MDLC_OK)
        return status3(st);
    for (i = 0; i < nValueReferences; i++) {
        if (mdlc_fmu_get_value(f, fn, valueReferences[i], MDLC_FMU_INTEGER, &d) != MDLC_OK)
            return fmi3Error;
        values[i] = to_int32(d);
    }
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Boolean values[], size_t nValues)
{
    static const char fn[] = "fmi3GetBoolean";
    size_t i;
    double d;
    int st;
    INSTANCE(instance);
    if (check_sizes(f, fn, valueReferences, nValueReferences, values, nValues) != MDLC_OK)
        return fmi3Error;
    if ((st = mdlc_fmu_prepare_get(f, fn)) != MDLC_OK)
        return status3(st);
    for (i = 0; i < nValueReferences; i++) {
        if (mdlc_fmu_get_value(f, fn, valueReferences[i], MDLC_FMU_BOOLEAN, &d) != MDLC_OK)
            return fmi3Error;
        values[i] = d != 0.0;
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    static const char fn[] = "fmi3SetFloat64";
    size_t i;
    INSTANCE(instance);
    if (check_sizes(f, fn, valueReferences, nValueReferences, values, nValues) != MDLC_OK ||
        mdlc_fmu_prepare_set(f, fn) != MDLC_OK)
        return fmi3Error;
    for (i = 0; i < nValueReferences; i++)
        if (mdlc_fmu_set_value(f, fn, valueReferences[i], MDLC_FMU_REAL, values[i]) != MDLC_OK)
            return fmi3Error;
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Int32 values[], size_t nValues)
{
    static const char fn[] = "fmi3SetInt32";
    size_t i;
    INSTANCE(instance);
    if (check_sizes(f, fn, valueReferences, nValueReferences, values, nValues) != MDLC_OK ||
        mdlc_fmu_prepare_set(f, fn) != MDLC_OK)
        return fmi3Error;
    for (i = 0; i < nValueReferences; i++)
        if (mdlc_fmu_set_value(f, fn, valueReferences[i], MDLC_FMU_INTEGER, (double)values[i]) !=
            MDLC_OK)
            return fmi3Error;
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Boolean values[], size_t nValues)
{
    static const char fn[] = "fmi3SetBoolean";
    size_t i;
    INSTANCE(instance);
    if (check_sizes(f, fn, valueReferences, nValueReferences, values, nValues) != MDLC_OK ||
        mdlc_fmu_prepare_set(f, fn) != MDLC_OK)
        return fmi3Error;
    for (i = 0; i < nValueReferences; i++)
        if (mdlc_fmu_set_value(f, fn, valueReferences[i], MDLC_FMU_BOOLEAN,
                               values[i] ? 1.0 : 0.0) != MDLC_OK)
            return fmi3Error;
    return fmi3OK;
}

/* Types the model never has: an empty request is fine, any reference is unknown. */
static fmi3Status no_such_type(fmi3Instance instance, const char *fn, const fmi3ValueReference *vr,
                               size_t nvr, const void *values, size_t n_values, int setter)
{
    INSTANCE(instance);
    if (mdlc_fmu_check_array(f, fn, vr, nvr, values, n_values) != MDLC_OK)
        return fmi3Error;
    if ((setter ? mdlc_fmu_prepare_set(f, fn) : mdlc_fmu_allowed(f, fn, MDLC_FMU_ANY_MODE)) !=
        MDLC_OK)
        return fmi3Error;
    if (nvr > 0)
        return status3(mdlc_fmu_fail(f, MDLC_ERROR, "%s: unknown value reference %u (the model"
                                     " has no variables of this type)", fn, vr[0]));
    return fmi3OK;
}

#define NO_SUCH_GETTER(NAME, TYPE)                                                              \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference valueReferences[],          \
                    size_t nValueReferences, TYPE values[], size_t nValues)                     \
    {                                                                                           \
        return no_such_type(instance, #NAME, valueReferences, nValueReferences, values, nValues, \
                            0);                                                                 \
    }
#define NO_SUCH_SETTER(NAME, TYPE)                                                              \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference valueReferences[],          \
                    size_t nValueReferences, const TYPE values[], size_t nValues)               \
    {                                                                                           \
        return no_such_type(instance, #NAME, valueReferences, nValueReferences, values, nValues, \
                            1);                                                                 \
    }

NO_SUCH_GETTER(fmi3GetFloat32, fmi3Float32)
NO_SUCH_GETTER(fmi3GetInt8, fmi3Int8)
NO_SUCH_GETTER(fmi3GetUInt8, fmi3UInt8)
NO_SUCH_GETTER(fmi3GetInt16, fmi3Int16)
NO_SUCH_GETTER(fmi3GetUInt16, fmi3UInt16)
NO_SUCH_GETTER(fmi3GetUInt32, fmi3UInt32)
NO_SUCH_GETTER(fmi3GetInt64, fmi3Int64)
NO_SUCH_GETTER(fmi3GetUInt64, fmi3UInt64)
NO_SUCH_GETTER(fmi3GetString, fmi3String)
NO_SUCH_SETTER(fmi3SetFloat32, fmi3Float32)
NO_SUCH_SETTER(fmi3SetInt8, fmi3Int8)
NO_SUCH_SETTER(fmi3SetUInt8, fmi3UInt8)
NO_SUCH_SETTER(fmi3SetInt16, fmi3Int16)
NO_SUCH_SETTER(fmi3SetUInt16, fmi3UInt16)
NO_SUCH_SETTER(fmi3SetUInt32, fmi3UInt32)
NO_SUCH_SETTER(fmi3SetInt64, fmi3Int64)
NO_SUCH_SETTER(fmi3SetUInt64, fmi3UInt64)
NO_SUCH_SETTER(fmi3SetString, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues)
{
    (void)valueSizes;
    return no_such_type(instance, "fmi3GetBinary", valueReferences, nValueReferences, values,
                        nValues, 0);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    (void)valueSizes;
    return no_such_type(instance, "fmi3SetBinary", valueReferences, nValueReferences, values,
                        nValues, 1);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[])
{
    return no_such_type(instance, "fmi3GetClock", valueReferences, nValueReferences, values,
                        nValueReferences, 0);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[])
{
    INSTANCE(instance);
    if (mdlc_fmu_check_array(f, "fmi3SetClock", valueReferences, nValueReferences, values,
                             nValueReferences) != MDLC_OK)
        return fmi3Error;
    if (nValueReferences > 0)
        return status3(mdlc_fmu_fail(f, MDLC_ERROR, "fmi3SetClock: unknown value reference %u"
                                     " (the model has no clocks)", valueReferences[0]));
    return fmi3OK;
}

/* ---------------------------------------------------------------- dependencies */

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    INSTANCE(instance);
    (void)valueReference;
    (void)nDependencies;
    return status3(mdlc_fmu_fail(f, MDLC_ERROR, "fmi3GetNumberOfVariableDependencies: not"
                                 " provided (the dependencies are in modelDescription.xml)"));
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t nDependencies)
{
    INSTANCE(instance);
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    return status3(mdlc_fmu_fail(f, MDLC_ERROR, "fmi3GetVariableDependencies: not provided (the"
                                 " dependencies are in modelDescription.xml)"));
}

/* ---------------------------------------------------------------- FMU states */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    INSTANCE(instance);
    return status3(mdlc_fmu_get_fmu_state(f, "fmi3GetFMUState", FMUState));
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    INSTANCE(instance);
    return status3(mdlc_fmu_set_fmu_state(f, "fmi3SetFMUState", FMUState));
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    INSTANCE(instance);
    return status3(mdlc_fmu_free_fmu_state(f, "fmi3FreeFMUState", FMUState));
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    INSTANCE(instance);
    return status3(mdlc_fmu_state_size(f, "fmi3SerializedFMUStateSize", FMUState, size));
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size)
{
    INSTANCE(instance);
    return status3(mdlc_fmu_serialize(f, "fmi3SerializeFMUState", FMUState, serializedState, size));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState)
{
    INSTANCE(instance);
    return status3(mdlc_fmu_deserialize(f, "fmi3DeserializeFMUState", serializedState, size,
                                        FMUState));
}

/* ---------------------------------------------------------------- derivatives */

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity)
{
    static const char fn[] = "fmi3GetDirectionalDerivative";
    INSTANCE(instance);
    if (nSeed != nKnowns || nSensitivity != nUnknowns)
        return status3(mdlc_fmu_fail(f, MDLC_ERROR, "%s: nSeed must be nKnowns and nSensitivity"
                                     " nUnknowns (all variables are scalars)", fn));
    return status3(mdlc_fmu_directional(f, fn, unknowns, nUnknowns, knowns, nKnowns, seed,
                                        sensitivity, 0));
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    static const char fn[] = "fmi3GetAdjointDerivative";
    INSTANCE(instance);
    if (nSeed != nUnknowns || nSensitivity != nKnowns)
        return status3(mdlc_fmu_fail(f, MDLC_ERROR, "%s: nSeed must be nUnknowns and nSensitivity"
                                     " nKnowns (all variables are scalars)", fn));
    return status3(mdlc_fmu_directional(f, fn, unknowns, nUnknowns, knowns, nKnowns, seed,
                                        sensitivity, 1));
}

/* ---------------------------------------------------------------- configuration, clocks */

static fmi3Status unsupported(fmi3Instance instance, const char *fn, const char *why)
{
    INSTANCE(instance);
    return status3(mdlc_fmu_fail(f, MDLC_ERROR, "%s: %s", fn, why));
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    return unsupported(instance, "fmi3EnterConfigurationMode",
                       "the FMU has no structural parameters that can be changed");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    return unsupported(instance, "fmi3ExitConfigurationMode", "not in configuration mode");
}

#define NO_CLOCKS "the model has no clocks"

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    return unsupported(instance, "fmi3GetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return unsupported(instance, "fmi3GetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    return unsupported(instance, "fmi3SetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return unsupported(instance, "fmi3SetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    return unsupported(instance, "fmi3SetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return unsupported(instance, "fmi3SetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    INSTANCE(instance);
    /* no clocked partitions: nothing to evaluate */
    return status3(mdlc_fmu_allowed(f, "fmi3EvaluateDiscreteStates", MDLC_FMU_EVENT));
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
{
    int again, terminate, nominals, values, defined, st;
    double next;
    INSTANCE(instance);
    if (discreteStatesNeedUpdate == NULL || terminateSimulation == NULL ||
        nominalsOfContinuousStatesChanged == NULL || valuesOfContinuousStatesChanged == NULL ||
        nextEventTimeDefined == NULL || nextEventTime == NULL)
        return status3(mdlc_fmu_fail(f, MDLC_ERROR, "fmi3UpdateDiscreteStates: NULL argument"));
    st = mdlc_fmu_update_discrete(f, "fmi3UpdateDiscreteStates", &again, &terminate, &nominals,
                                  &values, &defined, &next);
    if (st != MDLC_OK)
        return status3(st);
    *discreteStatesNeedUpdate = again != 0;
    *terminateSimulation = terminate != 0;
    *nominalsOfContinuousStatesChanged = nominals != 0;
    *valuesOfContinuousStatesChanged = values != 0;
    *nextEventTimeDefined = defined != 0;
    *nextEventTime = next;
    return fmi3OK;
}

/* ---------------------------------------------------------------- model exchange */

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    INSTANCE(instance);
    return status3(mdlc_fmu_enter_continuous_mode(f, "fmi3EnterContinuousTimeMode"));
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation)
{
    int enter, terminate, st;
    INSTANCE(instance);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (enterEventMode == NULL || terminateSimulation == NULL)
        return status3(mdlc_fmu_fail(f, MDLC_ERROR, "fmi3CompletedIntegratorStep: NULL argument"));
    st = mdlc_fmu_completed_step(f, "fmi3CompletedIntegratorStep", &enter, &terminate);
    if (st != MDLC_OK)
        return status3(st);
    *enterEventMode = enter != 0;
    *terminateSimulation = terminate != 0;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    INSTANCE(instance);
    return status3(mdlc_fmu_set_time(f, "fmi3SetTime", time));
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    INSTANCE(instance);
    return status3(mdlc_fmu_set_states(f, "fmi3SetContinuousStates", continuousStates,
                                       nContinuousStates));
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates)
{
    INSTANCE(instance);
    return status3(mdlc_fmu_get_derivatives(f, "fmi3GetContinuousStateDerivatives", derivatives,
                                            nContinuousStates));
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators)
{
    INSTANCE(instance);
    return status3(mdlc_fmu_get_event_indicators(f, "fmi3GetEventIndicators", eventIndicators,
                                                 nEventIndicators));
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    INSTANCE(instance);
    return status3(mdlc_fmu_get_states(f, "fmi3GetContinuousStates", continuousStates,
                                       nContinuousStates));
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates)
{
    INSTANCE(instance);
    return status3(mdlc_fmu_get_nominals(f, "fmi3GetNominalsOfContinuousStates", nominals,
                                         nContinuousStates));
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    INSTANCE(instance);
    if (nEventIndicators == NULL)
        return status3(mdlc_fmu_fail(f, MDLC_ERROR, "fmi3GetNumberOfEventIndicators: NULL"
                                     " argument"));
    *nEventIndicators = (size_t)mdlc_fmu_n_event_indicators(f);
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    INSTANCE(instance);
    if (nContinuousStates == NULL)
        return status3(mdlc_fmu_fail(f, MDLC_ERROR, "fmi3GetNumberOfContinuousStates: NULL"
                                     " argument"));
    *nContinuousStates = (size_t)f->model->n_states;
    return fmi3OK;
}

/* ---------------------------------------------------------------- co-simulation */

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    INSTANCE(instance);
    return status3(mdlc_fmu_enter_step_mode(f, "fmi3EnterStepMode"));
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues)
{
    INSTANCE(instance);
    (void)orders;
    if (check_sizes(f, "fmi3GetOutputDerivatives", valueReferences, nValueReferences, values,
                    nValues) != MDLC_OK)
        return fmi3Error;
    if (nValueReferences > 0)
        return status3(mdlc_fmu_fail(f, MDLC_ERROR, "fmi3GetOutputDerivatives: output derivatives"
                                     " are not provided (maxOutputDerivativeOrder is 0)"));
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    int st;
    INSTANCE(instance);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (eventHandlingNeeded == NULL || terminateSimulation == NULL || earlyReturn == NULL ||
        lastSuccessfulTime == NULL)
        return status3(mdlc_fmu_fail(f, MDLC_ERROR, "fmi3DoStep: NULL argument"));
    st = mdlc_fmu_do_step(f, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    *eventHandlingNeeded = fmi3False; /* events inside the step are handled by the FMU */
    /* terminate() inside the step: it ended there (lastSuccessfulTime) */
    *terminateSimulation = st == MDLC_OK && f->model_terminated ? fmi3True : fmi3False;
    *earlyReturn = *terminateSimulation &&
                   f->t < currentCommunicationPoint + communicationStepSize;
    *lastSuccessfulTime = f->last_successful_time;
    return status3(st);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    (void)clockReference;
    (void)activationTime;
    return unsupported(instance, "fmi3ActivateModelPartition",
                       "this FMU does not support scheduled execution");
}
