/* The PD controller FMU's FMI 3.0 co-simulation entry points over pd_core.c (the other functions refuse). */
#include <stdlib.h>
#include <string.h>

#include "fmi3_api.h"
#include "pd_core.h"

#ifndef PD_TOKEN
#error "PD_TOKEN (the instantiationToken of the model description) must be defined"
#endif

/* An FMI 3.0 instance: the neutral instance first, so a pointer to one is a pointer to both. */
typedef struct {
    PdInstance base;
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment environment;
} Fmi3Pd;

#define C(instance) ((PdInstance *)(instance))
#define S(status) ((status) == PD_OK ? fmi3OK : fmi3Error)
/* Every entry point with an instance refuses a NULL one. */
#define CHECK(instance) \
    do { \
        if ((instance) == NULL) { \
            return fmi3Error; \
        } \
    } while (0)

#ifndef PD_NOINSTANCE
/* No message holds a '#' (FMI 3.0 would read #vr# in one as a variable reference). */
static void emit(const PdInstance *base, int error, const char *message)
{
    const Fmi3Pd *c = (const Fmi3Pd *)base;
    if (c->logger != NULL) {
        c->logger(c->environment, error ? fmi3Error : fmi3OK,
                  error ? "logStatusError" : "logAll", message);
    }
}
#endif

static fmi3Instance refuse_instance(fmi3InstanceEnvironment environment,
                                    fmi3LogMessageCallback logger, const char *why)
{
    if (logger != NULL) {
        logger(environment, fmi3Error, "logStatusError", why);
    }
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
#ifdef PD_CRASH
    abort(); /* ends the host process: what a crashing controller FMU does to its importer */
#endif
    (void)resourcePath, (void)visible, (void)loggingOn, (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables, (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
#ifdef PD_NOINSTANCE
    (void)instanceName, (void)instantiationToken, (void)eventModeUsed;
    return refuse_instance(instanceEnvironment, logMessage,
                           "fmi3InstantiateCoSimulation: this variant (noinstance) never "
                           "instantiates");
#else
    if (instanceName == NULL || instanceName[0] == '\0') {
        return refuse_instance(instanceEnvironment, logMessage,
                               "fmi3InstantiateCoSimulation: instanceName is empty");
    }
    if (instantiationToken == NULL || strcmp(instantiationToken, PD_TOKEN) != 0) {
        return refuse_instance(instanceEnvironment, logMessage,
                               "fmi3InstantiateCoSimulation: the instantiationToken does not "
                               "match this FMU's");
    }
    if (eventModeUsed) {
        return refuse_instance(instanceEnvironment, logMessage,
                               "fmi3InstantiateCoSimulation: this FMU has no event mode");
    }
    Fmi3Pd *c = calloc(1, sizeof *c);
    char *name = malloc(strlen(instanceName) + 1);
    if (c == NULL || name == NULL) {
        free(c);
        free(name);
        return refuse_instance(instanceEnvironment, logMessage,
                               "fmi3InstantiateCoSimulation: out of memory");
    }
    strcpy(name, instanceName);
    c->logger = logMessage;
    c->environment = instanceEnvironment;
    pd_setup(&c->base, name, emit);
    return c;
#endif
}

void fmi3FreeInstance(fmi3Instance c)
{
    if (c != NULL) {
        free(C(c)->name);
        free(c);
    }
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    (void)loggingOn, (void)nCategories, (void)categories;
    CHECK(c);
    return fmi3OK;
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    CHECK(c);
    return S(pd_enter_initialization(C(c), "fmi3EnterInitializationMode", startTime));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c)
{
    CHECK(c);
    return S(pd_exit_initialization(C(c), "fmi3ExitInitializationMode"));
}

fmi3Status fmi3Terminate(fmi3Instance c)
{
    CHECK(c);
    return S(pd_terminate(C(c), "fmi3Terminate"));
}

fmi3Status fmi3Reset(fmi3Instance c)
{
    CHECK(c);
    pd_reset(C(c));
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues)
{
    CHECK(c);
    if (nValues != nvr) {
        return S(pd_refuse(C(c), "fmi3GetFloat64 of arrays (nValues != nValueReferences)"));
    }
    return S(pd_get(C(c), "fmi3GetFloat64", vr, nvr, values));
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues)
{
    CHECK(c);
    if (nValues != nvr) {
        return S(pd_refuse(C(c), "fmi3SetFloat64 of arrays (nValues != nValueReferences)"));
    }
    return S(pd_set(C(c), "fmi3SetFloat64", vr, nvr, values));
}

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *state)
{
    CHECK(c);
    return S(pd_get_state(C(c), "fmi3GetFMUState", state));
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state)
{
    CHECK(c);
    return S(pd_set_state(C(c), "fmi3SetFMUState", state));
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *state)
{
    CHECK(c);
    return S(pd_free_state(C(c), "fmi3FreeFMUState", state));
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK(c);
    const fmi3Status status = S(pd_do_step(C(c), "fmi3DoStep", currentCommunicationPoint,
                                           communicationStepSize));
    if (eventHandlingNeeded != NULL) {
        *eventHandlingNeeded = fmi3False;
    }
    if (terminateSimulation != NULL) {
        *terminateSimulation = fmi3False;
    }
    if (earlyReturn != NULL) {
        *earlyReturn = fmi3False;
    }
    if (lastSuccessfulTime != NULL) {
        *lastSuccessfulTime = C(c)->state.values[PD_TIME];
    }
    return status;
}

/* Model exchange and scheduled execution: this FMU has neither. */
#pragma GCC diagnostic ignored "-Wunused-parameter"
fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String token,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    return refuse_instance(instanceEnvironment, logMessage,
                           "fmi3InstantiateModelExchange: this FMU is for co-simulation only");
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String token, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption)
{
    return refuse_instance(instanceEnvironment, logMessage,
                           "fmi3InstantiateScheduledExecution: this FMU is for co-simulation "
                           "only");
}

/* The switches of one type, all or none: every value is checked before any is set. */
#define SET_SWITCHES(fn, accepted, convert) \
    do { \
        CHECK(c); \
        if (m != n) { \
            return S(pd_refuse(C(c), fn " of arrays (nValues != nValueReferences)")); \
        } \
        for (size_t i = 0; i < n; ++i) { \
            if (pd_check_switch(C(c), fn, accepted, vr[i], convert(v[i])) != PD_OK) { \
                return fmi3Error; \
            } \
        } \
        for (size_t i = 0; i < n; ++i) { \
            pd_put_switch(C(c), vr[i], convert(v[i])); \
        } \
        return fmi3OK; \
    } while (0)
#define GET_SWITCHES(fn, accepted, type) \
    do { \
        CHECK(c); \
        if (m != n) { \
            return S(pd_refuse(C(c), fn " of arrays (nValues != nValueReferences)")); \
        } \
        for (size_t i = 0; i < n; ++i) { \
            long long value; \
            if (pd_get_switch(C(c), fn, accepted, vr[i], &value) != PD_OK) { \
                return fmi3Error; \
            } \
            v[i] = (type)value; \
        } \
        return fmi3OK; \
    } while (0)
#define AS_INTEGER(x) ((long long)(x))
#define AS_BOOLEAN(x) ((long long)((x) ? 1 : 0))

/* mode is an Int32; law an enumeration, which FMI 3.0 sets with fmi3SetInt64. */
fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                        const fmi3Int32 v[], size_t m)
{
    SET_SWITCHES("fmi3SetInt32", PD_SWITCH(PD_MODE), AS_INTEGER);
}

fmi3Status fmi3SetInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                        const fmi3Int64 v[], size_t m)
{
    SET_SWITCHES("fmi3SetInt64", PD_SWITCH(PD_LAW), AS_INTEGER);
}

fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          const fmi3Boolean v[], size_t m)
{
    SET_SWITCHES("fmi3SetBoolean", PD_SWITCH(PD_USE_KV), AS_BOOLEAN);
}

fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Int32 v[],
                        size_t m)
{
    GET_SWITCHES("fmi3GetInt32", PD_SWITCH(PD_MODE), fmi3Int32);
}

fmi3Status fmi3GetInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Int64 v[],
                        size_t m)
{
    GET_SWITCHES("fmi3GetInt64", PD_SWITCH(PD_LAW), fmi3Int64);
}

fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          fmi3Boolean v[], size_t m)
{
    GET_SWITCHES("fmi3GetBoolean", PD_SWITCH(PD_USE_KV), fmi3Boolean);
}

/* The functions of features this FMU does not have: each refuses, its arguments unused. */
#define REFUSE(name, params) \
    fmi3Status name params \
    { \
        CHECK(c); \
        return S(pd_refuse(C(c), #name)); \
    }
typedef const fmi3ValueReference Vrs[];
#define REFUSE_GET(name, type) REFUSE(name, (fmi3Instance c, Vrs vr, size_t n, type v[], size_t m))
#define REFUSE_SET(name, type) \
    REFUSE(name, (fmi3Instance c, Vrs vr, size_t n, const type v[], size_t m))

REFUSE_GET(fmi3GetFloat32, fmi3Float32)
REFUSE_GET(fmi3GetInt8, fmi3Int8)
REFUSE_GET(fmi3GetUInt8, fmi3UInt8)
REFUSE_GET(fmi3GetInt16, fmi3Int16)
REFUSE_GET(fmi3GetUInt16, fmi3UInt16)
REFUSE_GET(fmi3GetUInt32, fmi3UInt32)
REFUSE_GET(fmi3GetUInt64, fmi3UInt64)
REFUSE_GET(fmi3GetString, fmi3String)
REFUSE_SET(fmi3SetFloat32, fmi3Float32)
REFUSE_SET(fmi3SetInt8, fmi3Int8)
REFUSE_SET(fmi3SetUInt8, fmi3UInt8)
REFUSE_SET(fmi3SetInt16, fmi3Int16)
REFUSE_SET(fmi3SetUInt16, fmi3UInt16)
REFUSE_SET(fmi3SetUInt32, fmi3UInt32)
REFUSE_SET(fmi3SetUInt64, fmi3UInt64)
REFUSE_SET(fmi3SetString, fmi3String)
REFUSE(fmi3GetBinary, (fmi3Instance c, Vrs vr, size_t n, size_t s[], fmi3Binary v[], size_t m))
REFUSE(fmi3SetBinary, (fmi3Instance c, Vrs vr, size_t n, const size_t s[], const fmi3Binary v[],
                       size_t m))
REFUSE(fmi3GetClock, (fmi3Instance c, Vrs vr, size_t n, fmi3Clock v[]))
REFUSE(fmi3SetClock, (fmi3Instance c, Vrs vr, size_t n, const fmi3Clock v[]))
REFUSE(fmi3EnterEventMode, (fmi3Instance c))
REFUSE(fmi3GetNumberOfVariableDependencies, (fmi3Instance c, fmi3ValueReference vr, size_t *n))
REFUSE(fmi3GetVariableDependencies, (fmi3Instance c, fmi3ValueReference vr, size_t e[],
                                     fmi3ValueReference k[], size_t ki[], fmi3DependencyKind d[],
                                     size_t n))
REFUSE(fmi3SerializedFMUStateSize, (fmi3Instance c, fmi3FMUState s, size_t *n))
REFUSE(fmi3SerializeFMUState, (fmi3Instance c, fmi3FMUState s, fmi3Byte b[], size_t n))
REFUSE(fmi3DeserializeFMUState, (fmi3Instance c, const fmi3Byte b[], size_t n, fmi3FMUState *s))
#ifdef PD_DIRECTIONAL
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, Vrs u, size_t nu, Vrs k, size_t nk,
                                        const fmi3Float64 s[], size_t ns, fmi3Float64 v[],
                                        size_t nv)
{
    CHECK(c);
    if (ns != nk || nv != nu) { /* one seed per known, one sensitivity per unknown (scalars) */
        pd_log(C(c), 1, "fmi3GetDirectionalDerivative: %zu seeds for %zu knowns, %zu "
                        "sensitivities for %zu unknowns", ns, nk, nv, nu);
        return fmi3Error;
    }
    return S(pd_directional(C(c), "fmi3GetDirectionalDerivative", u, nu, k, nk, s, v));
}
#else
REFUSE(fmi3GetDirectionalDerivative, (fmi3Instance c, Vrs u, size_t nu, Vrs k, size_t nk,
                                      const fmi3Float64 s[], size_t ns, fmi3Float64 v[],
                                      size_t nv))
#endif
REFUSE(fmi3GetAdjointDerivative, (fmi3Instance c, Vrs u, size_t nu, Vrs k, size_t nk,
                                  const fmi3Float64 s[], size_t ns, fmi3Float64 v[], size_t nv))
REFUSE(fmi3EnterConfigurationMode, (fmi3Instance c))
REFUSE(fmi3ExitConfigurationMode, (fmi3Instance c))
REFUSE(fmi3GetIntervalDecimal, (fmi3Instance c, Vrs vr, size_t n, fmi3Float64 v[],
                                fmi3IntervalQualifier q[]))
REFUSE(fmi3GetIntervalFraction, (fmi3Instance c, Vrs vr, size_t n, fmi3UInt64 v[],
                                 fmi3UInt64 r[], fmi3IntervalQualifier q[]))
REFUSE(fmi3GetShiftDecimal, (fmi3Instance c, Vrs vr, size_t n, fmi3Float64 v[]))
REFUSE(fmi3GetShiftFraction, (fmi3Instance c, Vrs vr, size_t n, fmi3UInt64 v[], fmi3UInt64 r[]))
REFUSE(fmi3SetIntervalDecimal, (fmi3Instance c, Vrs vr, size_t n, const fmi3Float64 v[]))
REFUSE(fmi3SetIntervalFraction, (fmi3Instance c, Vrs vr, size_t n, const fmi3UInt64 v[],
                                 const fmi3UInt64 r[]))
REFUSE(fmi3SetShiftDecimal, (fmi3Instance c, Vrs vr, size_t n, const fmi3Float64 v[]))
REFUSE(fmi3SetShiftFraction, (fmi3Instance c, Vrs vr, size_t n, const fmi3UInt64 v[],
                              const fmi3UInt64 r[]))
REFUSE(fmi3EvaluateDiscreteStates, (fmi3Instance c))
REFUSE(fmi3UpdateDiscreteStates, (fmi3Instance c, fmi3Boolean *a, fmi3Boolean *b,
                                  fmi3Boolean *d, fmi3Boolean *e, fmi3Boolean *f,
                                  fmi3Float64 *t))
REFUSE(fmi3EnterContinuousTimeMode, (fmi3Instance c))
REFUSE(fmi3CompletedIntegratorStep, (fmi3Instance c, fmi3Boolean n, fmi3Boolean *e,
                                     fmi3Boolean *t))
REFUSE(fmi3SetTime, (fmi3Instance c, fmi3Float64 t))
REFUSE(fmi3SetContinuousStates, (fmi3Instance c, const fmi3Float64 x[], size_t n))
REFUSE(fmi3GetContinuousStateDerivatives, (fmi3Instance c, fmi3Float64 x[], size_t n))
REFUSE(fmi3GetEventIndicators, (fmi3Instance c, fmi3Float64 x[], size_t n))
REFUSE(fmi3GetContinuousStates, (fmi3Instance c, fmi3Float64 x[], size_t n))
REFUSE(fmi3GetNominalsOfContinuousStates, (fmi3Instance c, fmi3Float64 x[], size_t n))
REFUSE(fmi3GetNumberOfEventIndicators, (fmi3Instance c, size_t *n))
REFUSE(fmi3GetNumberOfContinuousStates, (fmi3Instance c, size_t *n))
REFUSE(fmi3EnterStepMode, (fmi3Instance c))
REFUSE(fmi3GetOutputDerivatives, (fmi3Instance c, Vrs vr, size_t n, const fmi3Int32 o[],
                                  fmi3Float64 v[], size_t m))
REFUSE(fmi3ActivateModelPartition, (fmi3Instance c, fmi3ValueReference vr, fmi3Float64 t))
