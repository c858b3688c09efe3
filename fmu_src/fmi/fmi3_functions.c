/* The 75 FMI 3.0 entry points: each converts FMI 3.0 types and calls the version-neutral
 * instance layer (sr800_instance.h), as fmi2_functions.c does for FMI 2.0. What FMI 3.0 adds
 * is handled here: the time and event-indicator variables, a discarded step that leaves the
 * instance as it was, and refusals of the features this FMU does not have. */
#include <stdlib.h>
#include <string.h>

#include "fmi3_api.h"
#include "sr800_instance.h"

/* An FMI 3.0 instance: the neutral instance first, so a pointer to one is a pointer to both. */
typedef struct {
    Sr800Instance base;
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment environment;
} Fmi3Instance;

#define C(instance) ((Sr800Instance *)(instance))
#define S(status) ((fmi3Status)(status))
/* Every status goes through sr800_outcome: an error puts the instance in the error state. */
#define OUT(instance, status) S(sr800_outcome(C(instance), (status)))

static void emit(const Sr800Instance *base, Sr800Status status, const char *category,
                 const char *message)
{
    const Fmi3Instance *c = (const Fmi3Instance *)base;
    if (c->logger == NULL) {
        return;
    }
    /* FMI 3.0 reads #vr# in a message as a variable reference: a literal '#' is "##". */
    char escaped[1024];
    size_t n = 0;
    for (const char *p = message; *p != '\0' && n + 2 < sizeof escaped; ++p) {
        escaped[n++] = *p;
        if (*p == '#') {
            escaped[n++] = '#';
        }
    }
    escaped[n] = '\0';
    c->logger(c->environment, S(status), category, escaped);
}

/* A stand-in for the instance that could not be made, to log why through the host's logger. */
static Fmi3Instance probe(const char *name, fmi3InstanceEnvironment environment,
                          fmi3LogMessageCallback logger)
{
    Fmi3Instance p;
    memset(&p, 0, sizeof p);
    p.logger = logger;
    p.environment = environment;
    p.base.emit = emit;
    p.base.name = name != NULL ? name : "?";
    return p;
}

static fmi3Instance instantiate(const char *fn, Sr800Interface interface, fmi3String name,
                                fmi3String token, fmi3Boolean loggingOn,
                                fmi3InstanceEnvironment environment,
                                fmi3LogMessageCallback logger)
{
    const Fmi3Instance why = probe(name, environment, logger);
    if (name == NULL || name[0] == '\0') {
        sr800_log(&why.base, SR800_STATUS_ERROR, SR800_LOG_ERROR, "%s: instanceName is empty",
                  fn);
        return NULL;
    }
    if (token == NULL || strcmp(token, SR800_FMI3_INSTANTIATION_TOKEN) != 0) {
        sr800_log(&why.base, SR800_STATUS_ERROR, SR800_LOG_ERROR,
                  "%s: instantiationToken '%s' does not match this FMU's '%s'", fn,
                  token ? token : "(null)", SR800_FMI3_INSTANTIATION_TOKEN);
        return NULL;
    }
    Fmi3Instance *c = calloc(1, sizeof *c);
    const size_t name_len = strlen(name) + 1;
    char *copy = malloc(name_len);
    if (c == NULL || copy == NULL) {
        free(c);
        free(copy);
        sr800_log(&why.base, SR800_STATUS_ERROR, SR800_LOG_ERROR, "%s: out of memory", fn);
        return NULL;
    }
    memcpy(copy, name, name_len);
    c->logger = logger;
    c->environment = environment;
    c->base.emit = emit;
    c->base.allocate = calloc; /* FMI 3.0 has no memory callbacks: the C library's */
    c->base.release = free;
    sr800_instance_setup(&c->base, interface, copy, loggingOn != fmi3False);
    return c;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)resourcePath;
    (void)visible;
    return instantiate("fmi3InstantiateModelExchange", SR800_MODEL_EXCHANGE, instanceName,
                       instantiationToken, loggingOn, instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    static const char fn[] = "fmi3InstantiateCoSimulation";
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed; /* it never returns early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    const Fmi3Instance why = probe(instanceName, instanceEnvironment, logMessage);
    if (eventModeUsed != fmi3False) {
        sr800_log(&why.base, SR800_STATUS_ERROR, SR800_LOG_ERROR,
                  "%s: eventModeUsed is true, but the FMU has no event mode in co-simulation "
                  "(hasEventMode is false)", fn);
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        sr800_log(&why.base, SR800_STATUS_ERROR, SR800_LOG_ERROR,
                  "%s: %zu intermediate variables requested, but the FMU provides no "
                  "intermediate update (providesIntermediateUpdate is false)", fn,
                  nRequiredIntermediateVariables);
        return NULL;
    }
    return instantiate(fn, SR800_CO_SIMULATION, instanceName, instantiationToken, loggingOn,
                       instanceEnvironment, logMessage);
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
    const Fmi3Instance why = probe(instanceName, instanceEnvironment, logMessage);
    sr800_log(&why.base, SR800_STATUS_ERROR, SR800_LOG_ERROR,
              "fmi3InstantiateScheduledExecution: the FMU has no scheduled-execution interface");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    Sr800Instance *c = instance;
    if (c == NULL) {
        return;
    }
    free((void *)c->name);
    free(c);
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    return OUT(c, sr800_set_debug_logging(C(c), "fmi3SetDebugLogging", loggingOn != fmi3False,
                                          nCategories, categories));
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    static const char fn[] = "fmi3EnterInitializationMode";
    (void)toleranceDefined;
    (void)tolerance;
    Sr800Status status = sr800_setup_experiment(C(c), fn, startTime,
                                                stopTimeDefined != fmi3False, stopTime);
    if (status <= SR800_STATUS_WARNING) {
        status = sr800_enter_initialization(C(c), fn);
    }
    return OUT(c, status);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c)
{
    return OUT(c, sr800_exit_initialization(C(c), "fmi3ExitInitializationMode"));
}

fmi3Status fmi3EnterEventMode(fmi3Instance c)
{
    return OUT(c, sr800_enter_event_mode(C(c), "fmi3EnterEventMode"));
}

fmi3Status fmi3Terminate(fmi3Instance c) { return OUT(c, sr800_terminate(C(c), "fmi3Terminate")); }

fmi3Status fmi3Reset(fmi3Instance c) { return OUT(c, sr800_reset(C(c), "fmi3Reset")); }

/* --- variables --- */

/* FMI 3.0 passes the number of values as well; every variable here is a scalar. */
static Sr800Status check_values(Sr800Instance *c, const char *fn, size_t nvr, size_t n_values)
{
    if (n_values != nvr) {
        sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR,
                  "%s: nValues = %zu but %zu value references (every variable is a scalar)",
                  fn, n_values, nvr);
        return SR800_STATUS_ERROR;
    }
    return SR800_STATUS_OK;
}

static int any_fmi3_only(const fmi3ValueReference vr[], size_t n)
{
    for (size_t i = 0; vr != NULL && i < n; ++i) {
        if (vr[i] >= SR800_NUM_VARIABLES) {
            return 1;
        }
    }
    return 0;
}

/* The variables only FMI 3.0 has: the time, and the event indicators (in either interface). */
static Sr800Status get_fmi3_only(Sr800Instance *c, const char *fn, fmi3ValueReference vr,
                                 double *value)
{
    const Sr800HybridState *s = &c->core.hybrid;
    if (vr == SR800_FMI3_VR_TIME) {
        *value = s->time;
        return SR800_STATUS_OK;
    }
    if (vr < SR800_FMI3_VR_EVENT_INDICATOR_0 || vr >= SR800_FMI3_NUM_VARIABLES) {
        sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR, "%s: unknown value reference %u", fn,
                  (unsigned)vr);
        return SR800_STATUS_ERROR;
    }
    const Sr800Model m = sr800_model_at(c->core.v, s);
    const double tau[2] = {c->core.v[SR800_VR_tau1], c->core.v[SR800_VR_tau2]};
    double z[SR800_NUM_EVENT_INDICATORS];
    const Sr800Result res = sr800_event_indicators(&m, s->mode, s->x, tau, z);
    if (res != SR800_OK) {
        sr800_log_failure(c, SR800_STATUS_DISCARD, fn, res);
        return SR800_STATUS_DISCARD;
    }
    *value = z[vr - SR800_FMI3_VR_EVENT_INDICATOR_0];
    return SR800_STATUS_OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues)
{
    static const char fn[] = "fmi3GetFloat64";
    if (check_values(C(c), fn, nvr, nValues) != SR800_STATUS_OK) {
        return OUT(c, SR800_STATUS_ERROR);
    }
    if (!any_fmi3_only(vr, nvr)) {
        return OUT(c, sr800_get_reals(C(c), fn, vr, nvr, values));
    }
    if (sr800_check_state(C(c), fn, SR800_ST_GETTERS) != SR800_STATUS_OK ||
        sr800_check_array(C(c), fn, "values", values, nvr) != SR800_STATUS_OK) {
        return OUT(c, SR800_STATUS_ERROR);
    }
    Sr800Status status = SR800_STATUS_OK;
    for (size_t i = 0; i < nvr && status <= SR800_STATUS_WARNING; ++i) {
        const Sr800Status one = vr[i] < SR800_NUM_VARIABLES
                                    ? sr800_get_reals(C(c), fn, &vr[i], 1, &values[i])
                                    : get_fmi3_only(C(c), fn, vr[i], &values[i]);
        status = one > status ? one : status;
    }
    return OUT(c, status);
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues)
{
    static const char fn[] = "fmi3SetFloat64";
    if (check_values(C(c), fn, nvr, nValues) != SR800_STATUS_OK) {
        return OUT(c, SR800_STATUS_ERROR);
    }
    for (size_t i = 0; vr != NULL && i < nvr; ++i) {
        if (vr[i] == SR800_FMI3_VR_TIME) {
            sr800_log(C(c), SR800_STATUS_ERROR, SR800_LOG_ERROR,
                      "%s: time (value reference %u) is the independent variable and cannot be "
                      "set", fn, (unsigned)vr[i]);
            return OUT(c, SR800_STATUS_ERROR);
        }
        if (vr[i] >= SR800_FMI3_VR_EVENT_INDICATOR_0 && vr[i] < SR800_FMI3_NUM_VARIABLES) {
            sr800_log(C(c), SR800_STATUS_ERROR, SR800_LOG_ERROR,
                      "%s: z%u (value reference %u) cannot be set: it is calculated", fn,
                      (unsigned)(vr[i] - SR800_FMI3_VR_EVENT_INDICATOR_0 + 1), (unsigned)vr[i]);
            return OUT(c, SR800_STATUS_ERROR);
        }
    }
    return OUT(c, sr800_set_reals(C(c), fn, vr, nvr, values));
}

/* The variable types this FMU has none of: any value reference is unknown to them. */
#define NO_SUCH_GETTER(name, type)                                                            \
    fmi3Status name(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, type values[],  \
                    size_t nValues)                                                           \
    {                                                                                         \
        (void)nValues;                                                                        \
        return OUT(c, sr800_no_such_variables(C(c), #name, 0, vr, nvr, values));              \
    }
#define NO_SUCH_SETTER(name, type)                                                            \
    fmi3Status name(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,                \
                    const type values[], size_t nValues)                                      \
    {                                                                                         \
        (void)nValues;                                                                        \
        return OUT(c, sr800_no_such_variables(C(c), #name, 1, vr, nvr, values));              \
    }

NO_SUCH_GETTER(fmi3GetFloat32, fmi3Float32)
NO_SUCH_GETTER(fmi3GetInt8, fmi3Int8)
NO_SUCH_GETTER(fmi3GetUInt8, fmi3UInt8)
NO_SUCH_GETTER(fmi3GetInt16, fmi3Int16)
NO_SUCH_GETTER(fmi3GetUInt16, fmi3UInt16)
NO_SUCH_GETTER(fmi3GetInt32, fmi3Int32)
NO_SUCH_GETTER(fmi3GetUInt32, fmi3UInt32)
NO_SUCH_GETTER(fmi3GetInt64, fmi3Int64)
NO_SUCH_GETTER(fmi3GetUInt64, fmi3UInt64)
NO_SUCH_GETTER(fmi3GetBoolean, fmi3Boolean)
NO_SUCH_GETTER(fmi3GetString, fmi3String)
NO_SUCH_SETTER(fmi3SetFloat32, fmi3Float32)
NO_SUCH_SETTER(fmi3SetInt8, fmi3Int8)
NO_SUCH_SETTER(fmi3SetUInt8, fmi3UInt8)
NO_SUCH_SETTER(fmi3SetInt16, fmi3Int16)
NO_SUCH_SETTER(fmi3SetUInt16, fmi3UInt16)
NO_SUCH_SETTER(fmi3SetInt32, fmi3Int32)
NO_SUCH_SETTER(fmi3SetUInt32, fmi3UInt32)
NO_SUCH_SETTER(fmi3SetInt64, fmi3Int64)
NO_SUCH_SETTER(fmi3SetUInt64, fmi3UInt64)
NO_SUCH_SETTER(fmi3SetBoolean, fmi3Boolean)
NO_SUCH_SETTER(fmi3SetString, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues)
{
    (void)valueSizes;
    (void)nValues;
    return OUT(c, sr800_no_such_variables(C(c), "fmi3GetBinary", 0, vr, nvr, values));
}

fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues)
{
    (void)valueSizes;
    (void)nValues;
    return OUT(c, sr800_no_such_variables(C(c), "fmi3SetBinary", 1, vr, nvr, values));
}

fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Clock values[])
{
    return OUT(c, sr800_no_such_variables(C(c), "fmi3GetClock", 0, vr, nvr, values));
}

fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Clock values[])
{
    return OUT(c, sr800_no_such_variables(C(c), "fmi3SetClock", 1, vr, nvr, values));
}

/* --- features the FMU does not have: fmi3Error, with the capability that says so --- */

static fmi3Status lacks(fmi3Instance c, const char *fn, const char *why)
{
    if (sr800_check_state(C(c), fn, SR800_ST_ANY) != SR800_STATUS_OK) {
        return OUT(c, SR800_STATUS_ERROR);
    }
    sr800_log(C(c), SR800_STATUS_ERROR, SR800_LOG_ERROR, "%s: not supported: %s", fn, why);
    return OUT(c, SR800_STATUS_ERROR);
}

#define NO_CLOCKS "the FMU has no clocks"

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    (void)valueReference;
    (void)nDependencies;
    return lacks(c, "fmi3GetNumberOfVariableDependencies",
                 "providesPerElementDependencies is false (see ModelStructure)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies)
{
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    return lacks(c, "fmi3GetVariableDependencies",
                 "providesPerElementDependencies is false (see ModelStructure)");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return lacks(c, "fmi3GetAdjointDerivative", "providesAdjointDerivatives is false");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance c)
{
    return lacks(c, "fmi3EnterConfigurationMode", "the FMU has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance c)
{
    return lacks(c, "fmi3ExitConfigurationMode", "the FMU has no structural parameters");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                  fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])
{
    (void)vr;
    (void)nvr;
    (void)intervals;
    (void)qualifiers;
    return lacks(c, "fmi3GetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                   fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[])
{
    (void)vr;
    (void)nvr;
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    return lacks(c, "fmi3GetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                               fmi3Float64 shifts[])
{
    (void)vr;
    (void)nvr;
    (void)shifts;
    return lacks(c, "fmi3GetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                fmi3UInt64 counters[], fmi3UInt64 resolutions[])
{
    (void)vr;
    (void)nvr;
    (void)counters;
    (void)resolutions;
    return lacks(c, "fmi3GetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                  const fmi3Float64 intervals[])
{
    (void)vr;
    (void)nvr;
    (void)intervals;
    return lacks(c, "fmi3SetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)vr;
    (void)nvr;
    (void)counters;
    (void)resolutions;
    return lacks(c, "fmi3SetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                               const fmi3Float64 shifts[])
{
    (void)vr;
    (void)nvr;
    (void)shifts;
    return lacks(c, "fmi3SetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)vr;
    (void)nvr;
    (void)counters;
    (void)resolutions;
    return lacks(c, "fmi3SetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c)
{
    return lacks(c, "fmi3EvaluateDiscreteStates", NO_CLOCKS);
}

fmi3Status fmi3EnterStepMode(fmi3Instance c)
{
    return lacks(c, "fmi3EnterStepMode",
                 "co-simulation has no event mode to leave (hasEventMode is false)");
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    (void)clockReference;
    (void)activationTime;
    return lacks(c, "fmi3ActivateModelPartition", "the FMU has no scheduled execution");
}

/* --- directional derivatives, FMU state --- */

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity)
{
    static const char fn[] = "fmi3GetDirectionalDerivative";
    if (nSeed != nKnowns || nSensitivity != nUnknowns) {
        sr800_log(C(c), SR800_STATUS_ERROR, SR800_LOG_ERROR,
                  "%s: nSeed = %zu and nSensitivity = %zu must equal nKnowns = %zu and "
                  "nUnknowns = %zu (every variable is a scalar)", fn, nSeed, nSensitivity,
                  nKnowns, nUnknowns);
        return OUT(c, SR800_STATUS_ERROR);
    }
    return OUT(c, sr800_directional_derivative(C(c), fn, unknowns, nUnknowns, knowns, nKnowns,
                                               seed, sensitivity));
}

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *state)
{
    return OUT(c, sr800_get_snapshot(C(c), "fmi3GetFMUState", state));
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state)
{
    return OUT(c, sr800_set_snapshot(C(c), "fmi3SetFMUState", state));
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *state)
{
    return OUT(c, sr800_free_snapshot(C(c), "fmi3FreeFMUState", state));
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState state, size_t *size)
{
    return OUT(c, sr800_serialized_size(C(c), "fmi3SerializedFMUStateSize", state, size));
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState state, fmi3Byte serializedState[],
                                 size_t size)
{
    return OUT(c, sr800_serialize(C(c), "fmi3SerializeFMUState", state,
                                  (char *)serializedState, size));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *state)
{
    return OUT(c, sr800_deserialize(C(c), "fmi3DeserializeFMUState",
                                    (const char *)serializedState, size, state));
}

/* --- model exchange --- */

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    static const char fn[] = "fmi3UpdateDiscreteStates";
    const void *outputs[] = {discreteStatesNeedUpdate, terminateSimulation,
                             nominalsOfContinuousStatesChanged, valuesOfContinuousStatesChanged,
                             nextEventTimeDefined, nextEventTime};
    for (size_t i = 0; i < sizeof outputs / sizeof outputs[0]; ++i) {
        if (sr800_check_array(C(c), fn, "an output argument", outputs[i], 1) != SR800_STATUS_OK) {
            return OUT(c, SR800_STATUS_ERROR);
        }
    }
    Sr800EventInfo e;
    const Sr800Status status = sr800_new_discrete_states(C(c), fn, &e);
    if (status <= SR800_STATUS_WARNING) {
        *discreteStatesNeedUpdate = e.discrete_states_needed != 0;
        *terminateSimulation = e.terminate != 0;
        *nominalsOfContinuousStatesChanged = e.nominals_changed != 0;
        *valuesOfContinuousStatesChanged = e.values_changed != 0;
        *nextEventTimeDefined = e.next_event_time_defined != 0;
        *nextEventTime = e.next_event_time;
    }
    return OUT(c, status);
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c)
{
    return OUT(c, sr800_enter_continuous_time_mode(C(c), "fmi3EnterContinuousTimeMode"));
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    int enter = 0, terminate = 0;
    const Sr800Status status = sr800_completed_integrator_step(
        C(c), "fmi3CompletedIntegratorStep", enterEventMode != NULL ? &enter : NULL,
        terminateSimulation != NULL ? &terminate : NULL);
    if (status <= SR800_STATUS_WARNING) {
        *enterEventMode = enter != 0;
        *terminateSimulation = terminate != 0;
    }
    return OUT(c, status);
}

fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time)
{
    return OUT(c, sr800_set_time(C(c), "fmi3SetTime", time));
}

fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t nx)
{
    return OUT(c, sr800_set_continuous_states(C(c), "fmi3SetContinuousStates", x, nx));
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 derivatives[], size_t nx)
{
    return OUT(c, sr800_get_derivatives(C(c), "fmi3GetContinuousStateDerivatives", derivatives,
                                        nx));
}

fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 indicators[], size_t ni)
{
    return OUT(c, sr800_get_event_indicators(C(c), "fmi3GetEventIndicators", indicators, ni));
}

fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx)
{
    return OUT(c, sr800_get_continuous_states(C(c), "fmi3GetContinuousStates", x, nx));
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 nominals[], size_t nx)
{
    return OUT(c, sr800_get_nominals(C(c), "fmi3GetNominalsOfContinuousStates", nominals, nx));
}

static fmi3Status count(fmi3Instance c, const char *fn, size_t *n, size_t value)
{
    if (sr800_check_state(C(c), fn, SR800_ST_ANY) != SR800_STATUS_OK ||
        sr800_check_array(C(c), fn, "the count", n, 1) != SR800_STATUS_OK) {
        return OUT(c, SR800_STATUS_ERROR);
    }
    *n = value;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *nEventIndicators)
{
    return count(c, "fmi3GetNumberOfEventIndicators", nEventIndicators,
                 SR800_NUM_EVENT_INDICATORS);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *nContinuousStates)
{
    return count(c, "fmi3GetNumberOfContinuousStates", nContinuousStates, 4);
}

/* --- co-simulation --- */

fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues)
{
    (void)vr;
    (void)orders;
    (void)values;
    (void)nValues;
    return OUT(c, sr800_output_derivatives(C(c), "fmi3GetOutputDerivatives", nvr));
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    static const char fn[] = "fmi3DoStep";
    (void)noSetFMUStatePriorToCurrentPoint;
    const void *outputs[] = {eventHandlingNeeded, terminateSimulation, earlyReturn,
                             lastSuccessfulTime};
    for (size_t i = 0; i < sizeof outputs / sizeof outputs[0]; ++i) {
        if (sr800_check_array(C(c), fn, "an output argument", outputs[i], 1) != SR800_STATUS_OK) {
            return OUT(c, SR800_STATUS_ERROR);
        }
    }
    if (c == NULL) {
        return fmi3Error;
    }
    /* FMI 3.0: after fmi3Discard the FMU is in the state it was in before the call (FMI 2.0
     * keeps the state at the last good time instead, see sr800_do_step). */
    const Sr800Core before = C(c)->core;
    const Sr800Status status = sr800_do_step(C(c), fn, currentCommunicationPoint,
                                             communicationStepSize);
    if (status == SR800_STATUS_DISCARD) {
        C(c)->core = before;
    }
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = C(c)->core.last_successful_time;
    return OUT(c, status);
}
