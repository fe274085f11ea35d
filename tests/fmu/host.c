/*
 * host.c - a minimal FMI importer for the FMU tests: no Python, no mdlc, only
 * libc, libm and libdl. It dlopens an FMU's shared object and runs it.
 *
 *   host SO FMI GUID CYCLES STOP STEP TOL [options]
 *     FMI      2 or 3
 *     CYCLES   instantiate / simulate / free cycles (alternating ME and CS)
 *     STOP     stop time; STEP the ME RK4 step and the CS communication step
 *     TOL      the tolerance passed to the FMU (CS integrator)
 *   options:
 *     --param VR=VALUE    set a Real parameter or state start value before initialization
 *     --out VR[,VR...]    print these Reals at the end of the first ME and CS cycles
 *     --kinds me|cs|both  which interfaces to run (default both)
 *     --check-errors      first run the bad-call checks (NULL pointers, wrong value
 *                         references, wrong states, FMU states) and the two-instance check
 *     --states N          the number of continuous states (for ME and the state checks)
 *     --der VR            a value reference that is a derivative (for the checks)
 *
 * Prints "me v1 v2 ...", "cs v1 v2 ..." and finally "ok"; exits 1 on the first failed check.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

#define MAX_REFS 64

static int n_logged = 0, last_status = -1;
static char last_message[1024];

static void fail(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "host: FAILED: ");
    vfprintf(stderr, fmt, ap);
    fprintf(stderr, "\n");
    va_end(ap);
    exit(1);
}

#define CHECK(cond, ...)                                                                        \
    do {                                                                                        \
        if (!(cond))                                                                            \
            fail(__VA_ARGS__);                                                                  \
    } while (0)

static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                    fmi2String category, fmi2String message, ...)
{
    va_list ap;
    (void)env;
    (void)name;
    (void)category;
    va_start(ap, message);
    vsnprintf(last_message, sizeof last_message, message, ap);
    va_end(ap);
    n_logged++;
    last_status = (int)status;
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                    fmi3String message)
{
    (void)env;
    (void)category;
    snprintf(last_message, sizeof last_message, "%s", message);
    n_logged++;
    last_status = (int)status;
}

/* an error was returned and logged */
#define EXPECT_ERROR(call, what)                                                                \
    do {                                                                                        \
        int before_ = n_logged;                                                                 \
        int st_ = (int)(call);                                                                  \
        CHECK(st_ == 3, "%s: expected Error, got %d", what, st_);                               \
        CHECK(n_logged > before_ && last_status == 3, "%s: no error message logged", what);     \
    } while (0)
#define EXPECT_OK(call, what)                                                                   \
    do {                                                                                        \
        int st_ = (int)(call);                                                                  \
        CHECK(st_ == 0, "%s: expected OK, got %d (last message: %s)", what, st_, last_message); \
    } while (0)

/* dlsym into a function pointer (POSIX guarantees the representations match) */
static void load_fn(void *fn, size_t size, void *lib, const char *name)
{
    void *p = dlsym(lib, name);
    CHECK(p != NULL, "symbol %s not found", name);
    CHECK(size == sizeof p, "function pointer size");
    memcpy(fn, &p, sizeof p);
}

/* ------------------------------------------------------------------ options */

static const char *guid;
static double stop_time, step, tol;
static int n_par = 0, n_out = 0, n_states = 0, der_vr = -1;
static unsigned par_vr[MAX_REFS], out_vr[MAX_REFS];
static double par_val[MAX_REFS];
static int run_me = 1, run_cs = 1;

/* ------------------------------------------------------------------ FMI 2 */

typedef struct {
    fmi2InstantiateTYPE *Instantiate;
    fmi2FreeInstanceTYPE *FreeInstance;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode;
    fmi2TerminateTYPE *Terminate;
    fmi2ResetTYPE *Reset;
    fmi2GetRealTYPE *GetReal;
    fmi2SetRealTYPE *SetReal;
    fmi2GetIntegerTYPE *GetInteger;
    fmi2GetBooleanTYPE *GetBoolean;
    fmi2SetIntegerTYPE *SetInteger;
    fmi2GetFMUstateTYPE *GetFMUstate;
    fmi2SetFMUstateTYPE *SetFMUstate;
    fmi2FreeFMUstateTYPE *FreeFMUstate;
    fmi2SerializedFMUstateSizeTYPE *SerializedFMUstateSize;
    fmi2SerializeFMUstateTYPE *SerializeFMUstate;
    fmi2DeSerializeFMUstateTYPE *DeSerializeFMUstate;
    fmi2GetDirectionalDerivativeTYPE *GetDirectionalDerivative;
    fmi2EnterEventModeTYPE *EnterEventMode;
    fmi2NewDiscreteStatesTYPE *NewDiscreteStates;
    fmi2EnterContinuousTimeModeTYPE *EnterContinuousTimeMode;
    fmi2CompletedIntegratorStepTYPE *CompletedIntegratorStep;
    fmi2SetTimeTYPE *SetTime;
    fmi2SetContinuousStatesTYPE *SetContinuousStates;
    fmi2GetDerivativesTYPE *GetDerivatives;
    fmi2GetEventIndicatorsTYPE *GetEventIndicators;
    fmi2GetContinuousStatesTYPE *GetContinuousStates;
    fmi2GetNominalsOfContinuousStatesTYPE *GetNominalsOfContinuousStates;
    fmi2DoStepTYPE *DoStep;
    fmi2GetRealStatusTYPE *GetRealStatus;
    fmi2SetDebugLoggingTYPE *SetDebugLogging;
} api2;

static api2 load2(void *lib)
{
    api2 a;
#define L2(name) load_fn(&a.name, sizeof a.name, lib, "fmi2" #name)
    L2(Instantiate);
    L2(FreeInstance);
    L2(SetupExperiment);
    L2(EnterInitializationMode);
    L2(ExitInitializationMode);
    L2(Terminate);
    L2(Reset);
    L2(GetReal);
    L2(SetReal);
    L2(GetInteger);
    L2(GetBoolean);
    L2(SetInteger);
    L2(GetFMUstate);
    L2(SetFMUstate);
    L2(FreeFMUstate);
    L2(SerializedFMUstateSize);
    L2(SerializeFMUstate);
    L2(DeSerializeFMUstate);
    L2(GetDirectionalDerivative);
    L2(EnterEventMode);
    L2(NewDiscreteStates);
    L2(EnterContinuousTimeMode);
    L2(CompletedIntegratorStep);
    L2(SetTime);
    L2(SetContinuousStates);
    L2(GetDerivatives);
    L2(GetEventIndicators);
    L2(GetContinuousStates);
    L2(GetNominalsOfContinuousStates);
    L2(DoStep);
    L2(GetRealStatus);
    L2(SetDebugLogging);
#undef L2
    return a;
}

static const fmi2CallbackFunctions callbacks2 = {logger2, calloc, free, NULL, NULL};

static fmi2Component start2(const api2 *a, fmi2Type type, const char *name, int with_params)
{
    fmi2Component c = a->Instantiate(name, type, guid, "", &callbacks2, fmi2False, fmi2False);
    int k;
    CHECK(c != NULL, "fmi2Instantiate failed: %s", last_message);
    EXPECT_OK(a->SetupExperiment(c, fmi2True, tol, 0.0, fmi2True, stop_time), "SetupExperiment");
    for (k = 0; with_params && k < n_par; k++)
        EXPECT_OK(a->SetReal(c, &par_vr[k], 1, &par_val[k]), "SetReal(parameter)");
    EXPECT_OK(a->EnterInitializationMode(c), "EnterInitializationMode");
    EXPECT_OK(a->ExitInitializationMode(c), "ExitInitializationMode");
    return c;
}

/* one RK4 step of size h of an ME instance in continuous-time mode */
static void rk4_step2(const api2 *a, fmi2Component c, double t, double h, double *x, double *k1,
                      double *k2, double *k3, double *k4, double *xt)
{
    int i, n = n_states;
    EXPECT_OK(a->SetTime(c, t), "SetTime");
    EXPECT_OK(a->SetContinuousStates(c, x, (size_t)n), "SetContinuousStates");
    EXPECT_OK(a->GetDerivatives(c, k1, (size_t)n), "GetDerivatives");
    for (i = 0; i < n; i++)
        xt[i] = x[i] + 0.5 * h * k1[i];
    EXPECT_OK(a->SetTime(c, t + 0.5 * h), "SetTime");
    EXPECT_OK(a->SetContinuousStates(c, xt, (size_t)n), "SetContinuousStates");
    EXPECT_OK(a->GetDerivatives(c, k2, (size_t)n), "GetDerivatives");
    for (i = 0; i < n; i++)
        xt[i] = x[i] + 0.5 * h * k2[i];
    EXPECT_OK(a->SetContinuousStates(c, xt, (size_t)n), "SetContinuousStates");
    EXPECT_OK(a->GetDerivatives(c, k3, (size_t)n), "GetDerivatives");
    for (i = 0; i < n; i++)
        xt[i] = x[i] + h * k3[i];
    EXPECT_OK(a->SetTime(c, t + h), "SetTime");
    EXPECT_OK(a->SetContinuousStates(c, xt, (size_t)n), "SetContinuousStates");
    EXPECT_OK(a->GetDerivatives(c, k4, (size_t)n), "GetDerivatives");
    for (i = 0; i < n; i++)
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    EXPECT_OK(a->SetContinuousStates(c, x, (size_t)n), "SetContinuousStates");
}

static void simulate_me2(const api2 *a, fmi2Component c, double *out)
{
    size_t n = (size_t)n_states;
    double *w = calloc(6 * n + 6, sizeof(double));
    double t = 0.0;
    long k, steps = (long)floor(stop_time / step + 0.5);
    fmi2EventInfo ei;
    fmi2Boolean enter, term;
    CHECK(w != NULL, "out of memory");
    EXPECT_OK(a->NewDiscreteStates(c, &ei), "NewDiscreteStates");
    CHECK(!ei.newDiscreteStatesNeeded && !ei.terminateSimulation, "unexpected event info");
    EXPECT_OK(a->EnterContinuousTimeMode(c), "EnterContinuousTimeMode");
    EXPECT_OK(a->GetContinuousStates(c, w, n), "GetContinuousStates");
    for (k = 0; k < steps; k++) {
        double h = k + 1 == steps ? stop_time - t : step;
        rk4_step2(a, c, t, h, w, w + n, w + 2 * n, w + 3 * n, w + 4 * n, w + 5 * n);
        t = k + 1 == steps ? stop_time : t + h;
        EXPECT_OK(a->CompletedIntegratorStep(c, fmi2True, &enter, &term), "CompletedIntegratorStep");
        CHECK(!enter && !term, "unexpected step event");
    }
    EXPECT_OK(a->SetTime(c, stop_time), "SetTime");
    EXPECT_OK(a->GetReal(c, out_vr, (size_t)n_out, out), "GetReal(outputs)");
    free(w);
}

static void simulate_cs2(const api2 *a, fmi2Component c, double *out)
{
    double t = 0.0;
    long k, steps = (long)floor(stop_time / step + 0.5);
    for (k = 0; k < steps; k++) {
        double next = k + 1 == steps ? stop_time : (double)(k + 1) * step;
        EXPECT_OK(a->DoStep(c, t, next - t, fmi2True), "DoStep");
        t = next;
    }
    EXPECT_OK(a->GetReal(c, out_vr, (size_t)n_out, out), "GetReal(outputs)");
}

static void print_values(const char *label, const double *v)
{
    int k;
    printf("%s", label);
    for (k = 0; k < n_out; k++)
        printf(" %.17g", v[k]);
    printf("\n");
}

static void check_errors2(const api2 *a)
{
    fmi2Component c;
    fmi2Real r = 0.0, x[MAX_REFS];
    fmi2Integer iv;
    fmi2ValueReference bad = 999999u, vr0 = 0u;
    fmi2FMUstate s = NULL, s2 = NULL;
    fmi2EventInfo ei;
    size_t size = 0;
    char *bytes;
    double before[MAX_REFS], after[MAX_REFS];
    int k;

    /* instantiation refuses bad arguments without crashing */
    CHECK(a->Instantiate("i", fmi2CoSimulation, "{not-the-guid}", "", &callbacks2, 0, 0) == NULL,
          "wrong GUID accepted");
    CHECK(last_status == 3 && strstr(last_message, "GUID") != NULL, "no GUID message");
    CHECK(a->Instantiate(NULL, fmi2CoSimulation, guid, "", &callbacks2, 0, 0) == NULL,
          "NULL name accepted");
    CHECK(a->Instantiate("i", fmi2CoSimulation, guid, "", NULL, 0, 0) == NULL,
          "NULL callbacks accepted");
    CHECK(a->Instantiate("i", (fmi2Type)7, guid, "", &callbacks2, 0, 0) == NULL,
          "bad fmuType accepted");

    /* a NULL instance is an error for every function */
    CHECK(a->SetupExperiment(NULL, 0, 0, 0, 0, 0) == fmi2Error, "NULL instance");
    CHECK(a->EnterInitializationMode(NULL) == fmi2Error, "NULL instance");
    CHECK(a->GetReal(NULL, &vr0, 1, &r) == fmi2Error, "NULL instance");
    CHECK(a->DoStep(NULL, 0, 0.1, 0) == fmi2Error, "NULL instance");
    CHECK(a->GetDerivatives(NULL, x, 1) == fmi2Error, "NULL instance");
    CHECK(a->Reset(NULL) == fmi2Error, "NULL instance");
    a->FreeInstance(NULL);

    c = a->Instantiate("checks", fmi2CoSimulation, guid, "", &callbacks2, fmi2False, fmi2False);
    CHECK(c != NULL, "instantiate");
    EXPECT_ERROR(a->GetReal(c, &vr0, 1, &r), "GetReal before initialization");
    EXPECT_ERROR(a->EnterInitializationMode(c), "a call in the error state");
    EXPECT_OK(a->Reset(c), "Reset");
    EXPECT_ERROR(a->SetReal(c, &bad, 1, &r), "SetReal(unknown vr)");
    EXPECT_OK(a->Reset(c), "Reset");
    EXPECT_ERROR(a->SetReal(c, NULL, 1, &r), "SetReal(NULL vr)");
    EXPECT_OK(a->Reset(c), "Reset");
    EXPECT_ERROR(a->SetDebugLogging(c, fmi2True, 1, (const fmi2String[]){"noSuchCategory"}),
                 "unknown log category");
    EXPECT_OK(a->Reset(c), "Reset");
    EXPECT_OK(a->SetDebugLogging(c, fmi2True, 0, NULL), "SetDebugLogging");
    EXPECT_ERROR(a->DoStep(c, 0.0, 0.1, fmi2True), "DoStep before initialization");
    EXPECT_OK(a->Reset(c), "Reset");
    EXPECT_OK(a->SetupExperiment(c, fmi2True, tol, 0.0, fmi2True, stop_time), "SetupExperiment");
    EXPECT_OK(a->EnterInitializationMode(c), "EnterInitializationMode");
    if (der_vr >= 0) {
        fmi2ValueReference d = (fmi2ValueReference)der_vr;
        EXPECT_ERROR(a->SetReal(c, &d, 1, &r), "SetReal(a derivative)");
        EXPECT_OK(a->Reset(c), "Reset");
        EXPECT_OK(a->SetupExperiment(c, fmi2True, tol, 0.0, fmi2True, stop_time), "Setup");
        EXPECT_OK(a->EnterInitializationMode(c), "EnterInitializationMode");
        EXPECT_ERROR(a->GetInteger(c, &d, 1, &iv), "GetInteger(a Real)");
        EXPECT_OK(a->Reset(c), "Reset");
        EXPECT_OK(a->SetupExperiment(c, fmi2True, tol, 0.0, fmi2True, stop_time), "Setup");
        EXPECT_OK(a->EnterInitializationMode(c), "EnterInitializationMode");
    }
    EXPECT_OK(a->ExitInitializationMode(c), "ExitInitializationMode");
    if (n_par > 0)
        EXPECT_ERROR(a->SetReal(c, &par_vr[0], 1, &par_val[0]), "SetReal(parameter) after init");
    EXPECT_OK(a->Reset(c), "Reset");
    EXPECT_OK(a->SetupExperiment(c, fmi2True, tol, 0.0, fmi2True, stop_time), "Setup");
    EXPECT_OK(a->EnterInitializationMode(c), "EnterInitializationMode");
    EXPECT_OK(a->ExitInitializationMode(c), "ExitInitializationMode");
    EXPECT_ERROR(a->DoStep(c, 0.5 * step, step, fmi2True), "DoStep at the wrong time");
    EXPECT_OK(a->Reset(c), "Reset");
    EXPECT_OK(a->SetupExperiment(c, fmi2True, tol, 0.0, fmi2True, stop_time), "Setup");
    EXPECT_OK(a->EnterInitializationMode(c), "EnterInitializationMode");
    EXPECT_OK(a->ExitInitializationMode(c), "ExitInitializationMode");
    EXPECT_ERROR(a->DoStep(c, 0.0, 2.0 * stop_time + 1.0, fmi2True), "DoStep past the stop time");
    EXPECT_OK(a->Reset(c), "Reset");
    EXPECT_OK(a->SetupExperiment(c, fmi2True, tol, 0.0, fmi2True, stop_time), "Setup");
    EXPECT_OK(a->EnterInitializationMode(c), "EnterInitializationMode");
    EXPECT_OK(a->ExitInitializationMode(c), "ExitInitializationMode");
    EXPECT_ERROR(a->NewDiscreteStates(c, &ei), "NewDiscreteStates on a CS instance");
    EXPECT_OK(a->Reset(c), "Reset");

    /* FMU state: save at t = step, run on, restore, run again: the same values */
    EXPECT_OK(a->SetupExperiment(c, fmi2True, tol, 0.0, fmi2True, stop_time), "Setup");
    EXPECT_OK(a->EnterInitializationMode(c), "EnterInitializationMode");
    EXPECT_OK(a->ExitInitializationMode(c), "ExitInitializationMode");
    EXPECT_OK(a->DoStep(c, 0.0, step, fmi2True), "DoStep");
    EXPECT_OK(a->GetFMUstate(c, &s), "GetFMUstate");
    EXPECT_OK(a->DoStep(c, step, step, fmi2True), "DoStep");
    EXPECT_OK(a->GetReal(c, out_vr, (size_t)n_out, before), "GetReal");
    EXPECT_OK(a->SetFMUstate(c, s), "SetFMUstate");
    EXPECT_OK(a->GetRealStatus(c, fmi2LastSuccessfulTime, &r), "GetRealStatus");
    CHECK(fabs(r - step) < 1e-12, "restored time %g", r);
    EXPECT_OK(a->DoStep(c, step, step, fmi2True), "DoStep after SetFMUstate");
    EXPECT_OK(a->GetReal(c, out_vr, (size_t)n_out, after), "GetReal");
    for (k = 0; k < n_out; k++)
        CHECK(before[k] == after[k],
              "FMU state: %g != %g", before[k], after[k]);
    EXPECT_OK(a->SerializedFMUstateSize(c, s, &size), "SerializedFMUstateSize");
    bytes = malloc(size);
    CHECK(bytes != NULL, "out of memory");
    EXPECT_OK(a->SerializeFMUstate(c, s, bytes, size), "SerializeFMUstate");
    EXPECT_OK(a->DeSerializeFMUstate(c, bytes, size, &s2), "DeSerializeFMUstate");
    EXPECT_OK(a->SetFMUstate(c, s2), "SetFMUstate(deserialized)");
    EXPECT_ERROR(a->DeSerializeFMUstate(c, bytes, size - 1, &s2), "DeSerialize(truncated)");
    EXPECT_OK(a->SetFMUstate(c, s), "SetFMUstate restores from the error state");
    bytes[0] ^= 0x55;
    EXPECT_ERROR(a->DeSerializeFMUstate(c, bytes, size, &s2), "DeSerialize(garbage)");
    free(bytes);
    EXPECT_OK(a->FreeFMUstate(c, &s), "FreeFMUstate");
    EXPECT_OK(a->FreeFMUstate(c, &s2), "FreeFMUstate");
    CHECK(s == NULL && s2 == NULL, "FreeFMUstate leaves the pointer");
    a->FreeInstance(c);

    /* model exchange: wrong sizes and wrong modes */
    c = a->Instantiate("checks-me", fmi2ModelExchange, guid, "", &callbacks2, fmi2False, fmi2False);
    CHECK(c != NULL, "instantiate ME");
    EXPECT_OK(a->SetupExperiment(c, fmi2False, 0, 0.0, fmi2False, 0), "Setup");
    EXPECT_OK(a->EnterInitializationMode(c), "EnterInitializationMode");
    EXPECT_OK(a->ExitInitializationMode(c), "ExitInitializationMode");
    EXPECT_OK(a->NewDiscreteStates(c, &ei), "NewDiscreteStates");
    EXPECT_ERROR(a->NewDiscreteStates(c, NULL), "NewDiscreteStates(NULL)");
    EXPECT_OK(a->Reset(c), "Reset");
    EXPECT_OK(a->SetupExperiment(c, fmi2False, 0, 0.0, fmi2False, 0), "Setup");
    EXPECT_OK(a->EnterInitializationMode(c), "EnterInitializationMode");
    EXPECT_OK(a->ExitInitializationMode(c), "ExitInitializationMode");
    EXPECT_OK(a->EnterContinuousTimeMode(c), "EnterContinuousTimeMode");
    EXPECT_ERROR(a->SetContinuousStates(c, x, (size_t)n_states + 1), "SetContinuousStates(n+1)");
    EXPECT_OK(a->Reset(c), "Reset");
    EXPECT_OK(a->SetupExperiment(c, fmi2False, 0, 0.0, fmi2False, 0), "Setup");
    EXPECT_OK(a->EnterInitializationMode(c), "EnterInitializationMode");
    EXPECT_OK(a->ExitInitializationMode(c), "ExitInitializationMode");
    EXPECT_OK(a->EnterContinuousTimeMode(c), "EnterContinuousTimeMode");
    if (n_states > 0)
        EXPECT_ERROR(a->GetDerivatives(c, NULL, (size_t)n_states), "GetDerivatives(NULL)");
    EXPECT_OK(a->Reset(c), "Reset");
    EXPECT_OK(a->SetupExperiment(c, fmi2False, 0, 0.0, fmi2False, 0), "Setup");
    EXPECT_OK(a->EnterInitializationMode(c), "EnterInitializationMode");
    EXPECT_OK(a->ExitInitializationMode(c), "ExitInitializationMode");
    EXPECT_ERROR(a->DoStep(c, 0.0, step, fmi2True), "DoStep on an ME instance");
    EXPECT_OK(a->Reset(c), "Reset");
    EXPECT_OK(a->GetNominalsOfContinuousStates(c, x, (size_t)n_states), "nominals");
    for (k = 0; k < n_states; k++)
        CHECK(x[k] > 0, "nominal %d is %g", k, x[k]);
    EXPECT_OK(a->SetupExperiment(c, fmi2False, 0, 0.0, fmi2False, 0), "Setup");
    EXPECT_OK(a->EnterInitializationMode(c), "EnterInitializationMode");
    EXPECT_ERROR(a->GetEventIndicators(c, x, 1000), "GetEventIndicators(1000)");
    a->FreeInstance(c);
}

/* two instances, the second with the parameters, stepped alternately, equal results as alone */
static void check_two_instances2(const api2 *a)
{
    double alone_a[MAX_REFS], alone_b[MAX_REFS], va[MAX_REFS], vb[MAX_REFS], t = 0.0;
    fmi2Component ca, cb;
    long k, steps = (long)floor(stop_time / step + 0.5);
    int j, differ = 0;
    ca = start2(a, fmi2CoSimulation, "alone-a", 0);
    simulate_cs2(a, ca, alone_a);
    a->FreeInstance(ca);
    cb = start2(a, fmi2CoSimulation, "alone-b", 1);
    simulate_cs2(a, cb, alone_b);
    a->FreeInstance(cb);
    ca = start2(a, fmi2CoSimulation, "a", 0);
    cb = start2(a, fmi2CoSimulation, "b", 1);
    for (k = 0; k < steps; k++) {
        double next = k + 1 == steps ? stop_time : (double)(k + 1) * step;
        EXPECT_OK(a->DoStep(ca, t, next - t, fmi2True), "DoStep(a)");
        EXPECT_OK(a->DoStep(cb, t, next - t, fmi2True), "DoStep(b)");
        t = next;
    }
    EXPECT_OK(a->GetReal(ca, out_vr, (size_t)n_out, va), "GetReal(a)");
    EXPECT_OK(a->GetReal(cb, out_vr, (size_t)n_out, vb), "GetReal(b)");
    for (j = 0; j < n_out; j++) {
        CHECK(va[j] == alone_a[j] && vb[j] == alone_b[j], "side by side differs from alone");
        differ |= va[j] != vb[j];
    }
    CHECK(n_par == 0 || differ, "the parameter did not change the second instance");
    a->FreeInstance(ca);
    a->FreeInstance(cb);
}

static void run2(void *lib, long cycles, int check_errors)
{
    api2 a = load2(lib);
    double out[MAX_REFS];
    long cycle;
    int printed_me = 0, printed_cs = 0;
    if (check_errors) {
        check_errors2(&a);
        if (run_cs)
            check_two_instances2(&a);
    }
    for (cycle = 0; cycle < cycles; cycle++) {
        int cs = run_me && run_cs ? (int)(cycle % 2) : run_cs;
        fmi2Component c = start2(&a, cs ? fmi2CoSimulation : fmi2ModelExchange, "cycle", 1);
        if (cs)
            simulate_cs2(&a, c, out);
        else
            simulate_me2(&a, c, out);
        EXPECT_OK(a.Terminate(c), "Terminate");
        EXPECT_OK(a.GetReal(c, out_vr, (size_t)n_out, out), "GetReal after Terminate");
        if (cs && !printed_cs) {
            print_values("cs", out);
            printed_cs = 1;
        }
        if (!cs && !printed_me) {
            print_values("me", out);
            printed_me = 1;
        }
        a.FreeInstance(c);
    }
}

/* ------------------------------------------------------------------ FMI 3 */

typedef struct {
    fmi3InstantiateModelExchangeTYPE *InstantiateModelExchange;
    fmi3InstantiateCoSimulationTYPE *InstantiateCoSimulation;
    fmi3InstantiateScheduledExecutionTYPE *InstantiateScheduledExecution;
    fmi3FreeInstanceTYPE *FreeInstance;
    fmi3EnterInitializationModeTYPE *EnterInitializationMode;
    fmi3ExitInitializationModeTYPE *ExitInitializationMode;
    fmi3TerminateTYPE *Terminate;
    fmi3ResetTYPE *Reset;
    fmi3GetFloat64TYPE *GetFloat64;
    fmi3SetFloat64TYPE *SetFloat64;
    fmi3GetInt32TYPE *GetInt32;
    fmi3GetUInt16TYPE *GetUInt16;
    fmi3GetFMUStateTYPE *GetFMUState;
    fmi3SetFMUStateTYPE *SetFMUState;
    fmi3FreeFMUStateTYPE *FreeFMUState;
    fmi3SerializedFMUStateSizeTYPE *SerializedFMUStateSize;
    fmi3SerializeFMUStateTYPE *SerializeFMUState;
    fmi3DeserializeFMUStateTYPE *DeserializeFMUState;
    fmi3UpdateDiscreteStatesTYPE *UpdateDiscreteStates;
    fmi3EnterContinuousTimeModeTYPE *EnterContinuousTimeMode;
    fmi3CompletedIntegratorStepTYPE *CompletedIntegratorStep;
    fmi3SetTimeTYPE *SetTime;
    fmi3SetContinuousStatesTYPE *SetContinuousStates;
    fmi3GetContinuousStateDerivativesTYPE *GetContinuousStateDerivatives;
    fmi3GetContinuousStatesTYPE *GetContinuousStates;
    fmi3GetNumberOfContinuousStatesTYPE *GetNumberOfContinuousStates;
    fmi3DoStepTYPE *DoStep;
    fmi3EnterConfigurationModeTYPE *EnterConfigurationMode;
} api3;

static api3 load3(void *lib)
{
    api3 a;
#define L3(name) load_fn(&a.name, sizeof a.name, lib, "fmi3" #name)
    L3(InstantiateModelExchange);
    L3(InstantiateCoSimulation);
    L3(InstantiateScheduledExecution);
    L3(FreeInstance);
    L3(EnterInitializationMode);
    L3(ExitInitializationMode);
    L3(Terminate);
    L3(Reset);
    L3(GetFloat64);
    L3(SetFloat64);
    L3(GetInt32);
    L3(GetUInt16);
    L3(GetFMUState);
    L3(SetFMUState);
    L3(FreeFMUState);
    L3(SerializedFMUStateSize);
    L3(SerializeFMUState);
    L3(DeserializeFMUState);
    L3(UpdateDiscreteStates);
    L3(EnterContinuousTimeMode);
    L3(CompletedIntegratorStep);
    L3(SetTime);
    L3(SetContinuousStates);
    L3(GetContinuousStateDerivatives);
    L3(GetContinuousStates);
    L3(GetNumberOfContinuousStates);
    L3(DoStep);
    L3(EnterConfigurationMode);
#undef L3
    return a;
}

static fmi3Instance start3(const api3 *a, int cs, const char *name, int with_params)
{
    fmi3Instance c = cs ? a->InstantiateCoSimulation(name, guid, NULL, fmi3False, fmi3False,
                                                      fmi3False, fmi3False, NULL, 0, NULL,
                                                      logger3, NULL)
                        : a->InstantiateModelExchange(name, guid, NULL, fmi3False, fmi3False,
                                                      NULL, logger3);
    int k;
    CHECK(c != NULL, "fmi3Instantiate failed: %s", last_message);
    for (k = 0; with_params && k < n_par; k++)
        EXPECT_OK(a->SetFloat64(c, &par_vr[k], 1, &par_val[k], 1), "SetFloat64(parameter)");
    EXPECT_OK(a->EnterInitializationMode(c, fmi3True, tol, 0.0, fmi3True, stop_time),
              "EnterInitializationMode");
    EXPECT_OK(a->ExitInitializationMode(c), "ExitInitializationMode");
    return c;
}

static void simulate_me3(const api3 *a, fmi3Instance c, double *out)
{
    size_t n = (size_t)n_states, nx = 99;
    double *w = calloc(6 * n + 6, sizeof(double)), *x, *k1, *k2, *k3, *k4, *xt, t = 0.0;
    long k, steps = (long)floor(stop_time / step + 0.5);
    fmi3Boolean b1, b2, b3, b4, b5, enter, term;
    fmi3Float64 next;
    size_t i;
    CHECK(w != NULL, "out of memory");
    x = w;
    k1 = w + n;
    k2 = w + 2 * n;
    k3 = w + 3 * n;
    k4 = w + 4 * n;
    xt = w + 5 * n;
    EXPECT_OK(a->GetNumberOfContinuousStates(c, &nx), "GetNumberOfContinuousStates");
    CHECK(nx == n, "%lu states reported, %lu expected", (unsigned long)nx, (unsigned long)n);
    EXPECT_OK(a->UpdateDiscreteStates(c, &b1, &b2, &b3, &b4, &b5, &next), "UpdateDiscreteStates");
    CHECK(!b1 && !b2 && !b5, "unexpected discrete update");
    EXPECT_OK(a->EnterContinuousTimeMode(c), "EnterContinuousTimeMode");
    EXPECT_OK(a->GetContinuousStates(c, x, n), "GetContinuousStates");
    for (k = 0; k < steps; k++) {
        double h = k + 1 == steps ? stop_time - t : step;
        EXPECT_OK(a->SetTime(c, t), "SetTime");
        EXPECT_OK(a->SetContinuousStates(c, x, n), "SetContinuousStates");
        EXPECT_OK(a->GetContinuousStateDerivatives(c, k1, n), "derivatives");
        for (i = 0; i < n; i++)
            xt[i] = x[i] + 0.5 * h * k1[i];
        EXPECT_OK(a->SetTime(c, t + 0.5 * h), "SetTime");
        EXPECT_OK(a->SetContinuousStates(c, xt, n), "SetContinuousStates");
        EXPECT_OK(a->GetContinuousStateDerivatives(c, k2, n), "derivatives");
        for (i = 0; i < n; i++)
            xt[i] = x[i] + 0.5 * h * k2[i];
        EXPECT_OK(a->SetContinuousStates(c, xt, n), "SetContinuousStates");
        EXPECT_OK(a->GetContinuousStateDerivatives(c, k3, n), "derivatives");
        for (i = 0; i < n; i++)
            xt[i] = x[i] + h * k3[i];
        EXPECT_OK(a->SetTime(c, t + h), "SetTime");
        EXPECT_OK(a->SetContinuousStates(c, xt, n), "SetContinuousStates");
        EXPECT_OK(a->GetContinuousStateDerivatives(c, k4, n), "derivatives");
        for (i = 0; i < n; i++)
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        EXPECT_OK(a->SetContinuousStates(c, x, n), "SetContinuousStates");
        t = k + 1 == steps ? stop_time : t + h;
        EXPECT_OK(a->CompletedIntegratorStep(c, fmi3True, &enter, &term), "CompletedIntegratorStep");
        CHECK(!enter && !term, "unexpected step event");
    }
    EXPECT_OK(a->SetTime(c, stop_time), "SetTime");
    EXPECT_OK(a->GetFloat64(c, out_vr, (size_t)n_out, out, (size_t)n_out), "GetFloat64(outputs)");
    free(w);
}

static void simulate_cs3(const api3 *a, fmi3Instance c, double *out)
{
    double t = 0.0, last = -1.0;
    long k, steps = (long)floor(stop_time / step + 0.5);
    fmi3Boolean event, term, early;
    for (k = 0; k < steps; k++) {
        double next = k + 1 == steps ? stop_time : (double)(k + 1) * step;
        EXPECT_OK(a->DoStep(c, t, next - t, fmi3True, &event, &term, &early, &last), "DoStep");
        CHECK(!event && !term && !early && last == next, "DoStep flags");
        t = next;
    }
    EXPECT_OK(a->GetFloat64(c, out_vr, (size_t)n_out, out, (size_t)n_out), "GetFloat64(outputs)");
}

static void check_errors3(const api3 *a)
{
    fmi3Instance c;
    fmi3Float64 r = 0.0, x[MAX_REFS], last;
    fmi3Int32 iv;
    fmi3UInt16 u16;
    fmi3ValueReference bad = 999999u, vr0 = 0u;
    fmi3FMUState s = NULL, s2 = NULL;
    fmi3Boolean b[5];
    size_t size = 0;
    unsigned char *bytes;
    double before[MAX_REFS], after[MAX_REFS];
    int k;

    CHECK(a->InstantiateCoSimulation("i", "{wrong}", NULL, 0, 0, 0, 0, NULL, 0, NULL, logger3,
                                     NULL) == NULL, "wrong token accepted");
    CHECK(last_status == 3, "no message for the wrong token");
    CHECK(a->InstantiateModelExchange(NULL, guid, NULL, 0, 0, NULL, logger3) == NULL,
          "NULL name accepted");
    CHECK(a->InstantiateModelExchange("i", NULL, NULL, 0, 0, NULL, NULL) == NULL,
          "NULL token accepted");
    CHECK(a->InstantiateScheduledExecution("i", guid, NULL, 0, 0, NULL, logger3, NULL, NULL,
                                           NULL) == NULL, "scheduled execution accepted");
    CHECK(a->GetFloat64(NULL, &vr0, 1, &r, 1) == fmi3Error, "NULL instance");
    CHECK(a->DoStep(NULL, 0, 1, 0, b, b, b, &last) == fmi3Error, "NULL instance");
    CHECK(a->Reset(NULL) == fmi3Error, "NULL instance");
    a->FreeInstance(NULL);

    c = a->InstantiateCoSimulation("checks", guid, NULL, 0, 0, 0, 0, NULL, 0, NULL, logger3, NULL);
    CHECK(c != NULL, "instantiate");
    EXPECT_ERROR(a->GetFloat64(c, &vr0, 1, &r, 1), "GetFloat64 before initialization");
    EXPECT_OK(a->Reset(c), "Reset");
    EXPECT_ERROR(a->SetFloat64(c, &bad, 1, &r, 1), "SetFloat64(unknown vr)");
    EXPECT_OK(a->Reset(c), "Reset");
    EXPECT_ERROR(a->SetFloat64(c, &vr0, 1, &r, 2), "SetFloat64(nValues != nvr)");
    EXPECT_OK(a->Reset(c), "Reset");
    EXPECT_ERROR(a->EnterConfigurationMode(c), "EnterConfigurationMode");
    EXPECT_OK(a->Reset(c), "Reset");
    EXPECT_OK(a->EnterInitializationMode(c, fmi3True, tol, 0.0, fmi3True, stop_time), "init");
    EXPECT_ERROR(a->GetUInt16(c, &vr0, 1, &u16, 1), "GetUInt16 of a Float64");
    EXPECT_OK(a->Reset(c), "Reset");
    EXPECT_OK(a->EnterInitializationMode(c, fmi3True, tol, 0.0, fmi3True, stop_time), "init");
    EXPECT_ERROR(a->GetInt32(c, &vr0, 1, &iv, 1), "GetInt32 of a Float64");
    EXPECT_OK(a->Reset(c), "Reset");
    EXPECT_OK(a->EnterInitializationMode(c, fmi3True, tol, 0.0, fmi3True, stop_time), "init");
    EXPECT_OK(a->ExitInitializationMode(c), "ExitInitializationMode");
    EXPECT_ERROR(a->DoStep(c, 0.0, step, fmi3True, NULL, b, b, &last), "DoStep(NULL flag)");
    EXPECT_OK(a->Reset(c), "Reset");
    EXPECT_OK(a->EnterInitializationMode(c, fmi3True, tol, 0.0, fmi3True, stop_time), "init");
    EXPECT_OK(a->ExitInitializationMode(c), "ExitInitializationMode");
    EXPECT_ERROR(a->UpdateDiscreteStates(c, b, b + 1, b + 2, b + 3, b + 4, &r),
                 "UpdateDiscreteStates in step mode");
    EXPECT_OK(a->Reset(c), "Reset");

    EXPECT_OK(a->EnterInitializationMode(c, fmi3True, tol, 0.0, fmi3True, stop_time), "init");
    EXPECT_OK(a->ExitInitializationMode(c), "ExitInitializationMode");
    EXPECT_OK(a->DoStep(c, 0.0, step, fmi3True, b, b + 1, b + 2, &last), "DoStep");
    EXPECT_OK(a->GetFMUState(c, &s), "GetFMUState");
    EXPECT_OK(a->DoStep(c, step, step, fmi3True, b, b + 1, b + 2, &last), "DoStep");
    EXPECT_OK(a->GetFloat64(c, out_vr, (size_t)n_out, before, (size_t)n_out), "GetFloat64");
    EXPECT_OK(a->SerializedFMUStateSize(c, s, &size), "SerializedFMUStateSize");
    bytes = malloc(size);
    CHECK(bytes != NULL, "out of memory");
    EXPECT_OK(a->SerializeFMUState(c, s, bytes, size), "SerializeFMUState");
    EXPECT_OK(a->DeserializeFMUState(c, bytes, size, &s2), "DeserializeFMUState");
    EXPECT_OK(a->SetFMUState(c, s2), "SetFMUState");
    EXPECT_OK(a->DoStep(c, step, step, fmi3True, b, b + 1, b + 2, &last), "DoStep");
    EXPECT_OK(a->GetFloat64(c, out_vr, (size_t)n_out, after, (size_t)n_out), "GetFloat64");
    for (k = 0; k < n_out; k++)
        CHECK(before[k] == after[k],
              "FMU state: %g != %g", before[k], after[k]);
    EXPECT_ERROR(a->DeserializeFMUState(c, bytes, 3, &s2), "Deserialize(short)");
    free(bytes);
    EXPECT_OK(a->FreeFMUState(c, &s), "FreeFMUState");
    EXPECT_OK(a->FreeFMUState(c, &s2), "FreeFMUState");
    a->FreeInstance(c);

    c = a->InstantiateModelExchange("checks-me", guid, NULL, 0, 0, NULL, logger3);
    CHECK(c != NULL, "instantiate ME");
    EXPECT_OK(a->EnterInitializationMode(c, fmi3False, 0, 0.0, fmi3False, 0), "init");
    EXPECT_OK(a->ExitInitializationMode(c), "ExitInitializationMode");
    EXPECT_ERROR(a->SetContinuousStates(c, x, (size_t)n_states + 3), "SetContinuousStates(n+3)");
    a->FreeInstance(c);
}

static void run3(void *lib, long cycles, int check_errors)
{
    api3 a = load3(lib);
    double out[MAX_REFS];
    long cycle;
    int printed_me = 0, printed_cs = 0;
    if (check_errors)
        check_errors3(&a);
    for (cycle = 0; cycle < cycles; cycle++) {
        int cs = run_me && run_cs ? (int)(cycle % 2) : run_cs;
        fmi3Instance c = start3(&a, cs, "cycle", 1);
        if (cs)
            simulate_cs3(&a, c, out);
        else
            simulate_me3(&a, c, out);
        EXPECT_OK(a.Terminate(c), "Terminate");
        if (cs && !printed_cs) {
            print_values("cs", out);
            printed_cs = 1;
        }
        if (!cs && !printed_me) {
            print_values("me", out);
            printed_me = 1;
        }
        a.FreeInstance(c);
    }
}

/* ------------------------------------------------------------------ main */

static void parse_refs(const char *text)
{
    char *copy = strdup(text), *tok, *save = NULL;
    CHECK(copy != NULL, "out of memory");
    for (tok = strtok_r(copy, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        CHECK(n_out < MAX_REFS, "too many --out references");
        out_vr[n_out++] = (unsigned)strtoul(tok, NULL, 10);
    }
    free(copy);
}

int main(int argc, char **argv)
{
    void *lib;
    int fmi, check = 0, i;
    long cycles;
    if (argc < 8) {
        fprintf(stderr, "usage: host SO FMI GUID CYCLES STOP STEP TOL [options]\n");
        return 2;
    }
    fmi = atoi(argv[2]);
    guid = argv[3];
    cycles = atol(argv[4]);
    stop_time = atof(argv[5]);
    step = atof(argv[6]);
    tol = atof(argv[7]);
    for (i = 8; i < argc; i++) {
        if (strcmp(argv[i], "--param") == 0 && i + 1 < argc) {
            char *eq = strchr(argv[++i], '=');
            CHECK(eq != NULL && n_par < MAX_REFS, "bad --param");
            par_vr[n_par] = (unsigned)strtoul(argv[i], NULL, 10);
            par_val[n_par++] = atof(eq + 1);
        } else if (strcmp(argv[i], "--out") == 0 && i + 1 < argc) {
            parse_refs(argv[++i]);
        } else if (strcmp(argv[i], "--kinds") == 0 && i + 1 < argc) {
            i++;
            run_me = strcmp(argv[i], "cs") != 0;
            run_cs = strcmp(argv[i], "me") != 0;
        } else if (strcmp(argv[i], "--states") == 0 && i + 1 < argc) {
            n_states = atoi(argv[++i]);
        } else if (strcmp(argv[i], "--der") == 0 && i + 1 < argc) {
            der_vr = atoi(argv[++i]);
        } else if (strcmp(argv[i], "--check-errors") == 0) {
            check = 1;
        } else {
            fprintf(stderr, "host: unknown option %s\n", argv[i]);
            return 2;
        }
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    CHECK(lib != NULL, "dlopen: %s", dlerror());
    if (fmi == 2)
        run2(lib, cycles, check);
    else
        run3(lib, cycles, check);
    dlclose(lib);
    printf("ok\n");
    return 0;
}
