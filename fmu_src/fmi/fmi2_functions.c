/* The 44 FMI 2.0 entry points: each converts FMI 2.0 types and calls the version-neutral
 * instance layer (sr800_instance.h); only instantiation and logging know FMI 2.0 callbacks. */
#include <string.h>

#include "fmi2_api.h"
#include "sr800_instance.h"

/* An FMI 2.0 instance: the neutral instance first, so a pointer to one is a pointer to both. */
typedef struct {
    Sr800Instance base;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
} Fmi2Instance;

#define C(component) ((Sr800Instance *)(component))
#define S(status) ((fmi2Status)(status))
/* Every status goes through sr800_outcome: an error puts the instance in the error state. */
#define OUT(component, status) S(sr800_outcome(C(component), (status)))

static void emit(const Sr800Instance *base, Sr800Status status, const char *category,
                 const char *message)
{
    const Fmi2Instance *c = (const Fmi2Instance *)base;
    if (c->logger == NULL) {
        return;
    }
    /* The text goes in as the format itself, with '%' doubled: importers that format it
     * print it as written, and importers that cannot take variadic arguments (ctypes
     * callbacks) need no proxy to read it. */
    char escaped[1024];
    size_t n = 0;
    for (const char *p = message; *p != '\0' && n + 2 < sizeof escaped; ++p) {
        escaped[n++] = *p;
        if (*p == '%') {
            escaped[n++] = '%';
        }
    }
    escaped[n] = '\0';
    c->logger(c->environment, base->name, S(status), category, escaped);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String resourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)resourceLocation;
    (void)visible;
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL) {
        return NULL; /* nothing to allocate with, nor to report through */
    }
    Fmi2Instance probe;
    memset(&probe, 0, sizeof probe);
    probe.logger = functions->logger;
    probe.environment = functions->componentEnvironment;
    probe.base.emit = emit;
    probe.base.name = instanceName ? instanceName : "?";
    if (instanceName == NULL || instanceName[0] == '\0') {
        sr800_log(&probe.base, SR800_STATUS_ERROR, SR800_LOG_ERROR,
                  "fmi2Instantiate: instanceName is empty");
        return NULL;
    }
    if (guid == NULL || strcmp(guid, SR800_GUID) != 0) {
        sr800_log(&probe.base, SR800_STATUS_ERROR, SR800_LOG_ERROR,
                  "fmi2Instantiate: GUID '%s' does not match this FMU's '%s'",
                  guid ? guid : "(null)", SR800_GUID);
        return NULL;
    }
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
        sr800_log(&probe.base, SR800_STATUS_ERROR, SR800_LOG_ERROR,
                  "fmi2Instantiate: unknown fmuType %d", (int)fmuType);
        return NULL;
    }
    Fmi2Instance *c = functions->allocateMemory(1, sizeof *c);
    const size_t name_len = strlen(instanceName) + 1;
    char *name = functions->allocateMemory(name_len, 1);
    if (c == NULL || name == NULL) {
        functions->freeMemory(c);
        functions->freeMemory(name);
        sr800_log(&probe.base, SR800_STATUS_ERROR, SR800_LOG_ERROR,
                  "fmi2Instantiate: out of memory");
        return NULL;
    }
    memcpy(name, instanceName, name_len);
    memset(c, 0, sizeof *c);
    c->logger = functions->logger;
    c->environment = functions->componentEnvironment;
    c->base.emit = emit;
    c->base.allocate = functions->allocateMemory;
    c->base.release = functions->freeMemory;
    sr800_instance_setup(&c->base,
                         fmuType == fmi2CoSimulation ? SR800_CO_SIMULATION : SR800_MODEL_EXCHANGE,
                         name, loggingOn != fmi2False);
    return c;
}

void fmi2FreeInstance(fmi2Component component)
{
    Sr800Instance *c = component;
    if (c == NULL) {
        return;
    }
    void (*release)(void *) = c->release;
    release((void *)c->name);
    release(c);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    return OUT(c, sr800_set_debug_logging(C(c), "fmi2SetDebugLogging", loggingOn != fmi2False,
                                     nCategories, categories));
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    (void)toleranceDefined;
    (void)tolerance;
    return OUT(c, sr800_setup_experiment(C(c), "fmi2SetupExperiment", startTime,
                                    stopTimeDefined != fmi2False, stopTime));
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    return OUT(c, sr800_enter_initialization(C(c), "fmi2EnterInitializationMode"));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    return OUT(c, sr800_exit_initialization(C(c), "fmi2ExitInitializationMode"));
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    return OUT(c, sr800_terminate(C(c), "fmi2Terminate"));
}

fmi2Status fmi2Reset(fmi2Component c)
{
    return OUT(c, sr800_reset(C(c), "fmi2Reset"));
}

/* --- variables --- */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    return OUT(c, sr800_get_reals(C(c), "fmi2GetReal", vr, nvr, value));
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    return OUT(c, sr800_set_reals(C(c), "fmi2SetReal", vr, nvr, value));
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    return OUT(c, sr800_no_such_variables(C(c), "fmi2GetInteger", 0, vr, nvr, value));
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    return OUT(c, sr800_no_such_variables(C(c), "fmi2GetBoolean", 0, vr, nvr, value));
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    return OUT(c, sr800_no_such_variables(C(c), "fmi2GetString", 0, vr, nvr, value));
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    return OUT(c, sr800_no_such_variables(C(c), "fmi2SetInteger", 1, vr, nvr, value));
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    return OUT(c, sr800_no_such_variables(C(c), "fmi2SetBoolean", 1, vr, nvr, value));
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    return OUT(c, sr800_no_such_variables(C(c), "fmi2SetString", 1, vr, nvr, value));
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    return OUT(c, sr800_directional_derivative(C(c), "fmi2GetDirectionalDerivative", vUnknown_ref,
                                          nUnknown, vKnown_ref, nKnown, dvKnown, dvUnknown));
}

/* --- FMU state --- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    return OUT(c, sr800_get_snapshot(C(c), "fmi2GetFMUstate", state));
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    return OUT(c, sr800_set_snapshot(C(c), "fmi2SetFMUstate", state));
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    return OUT(c, sr800_free_snapshot(C(c), "fmi2FreeFMUstate", state));
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    return OUT(c, sr800_serialized_size(C(c), "fmi2SerializedFMUstateSize", state, size));
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state,
                                 fmi2Byte serializedState[], size_t size)
{
    return OUT(c, sr800_serialize(C(c), "fmi2SerializeFMUstate", state, serializedState, size));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *state)
{
    return OUT(c, sr800_deserialize(C(c), "fmi2DeSerializeFMUstate", serializedState, size, state));
}

/* --- model exchange --- */

fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    return OUT(c, sr800_enter_event_mode(C(c), "fmi2EnterEventMode"));
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    Sr800EventInfo e;
    const Sr800Status status = sr800_new_discrete_states(C(c), "fmi2NewDiscreteStates",
                                                         info != NULL ? &e : NULL);
    if (status <= SR800_STATUS_WARNING) {
        info->newDiscreteStatesNeeded = e.discrete_states_needed ? fmi2True : fmi2False;
        info->terminateSimulation = e.terminate ? fmi2True : fmi2False;
        info->nominalsOfContinuousStatesChanged = e.nominals_changed ? fmi2True : fmi2False;
        info->valuesOfContinuousStatesChanged = e.values_changed ? fmi2True : fmi2False;
        info->nextEventTimeDefined = e.next_event_time_defined ? fmi2True : fmi2False;
        info->nextEventTime = e.next_event_time;
    }
    return OUT(c, status);
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    return OUT(c, sr800_enter_continuous_time_mode(C(c), "fmi2EnterContinuousTimeMode"));
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c,
                                       fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    int enter = 0, terminate = 0;
    const Sr800Status status = sr800_completed_integrator_step(
        C(c), "fmi2CompletedIntegratorStep", enterEventMode != NULL ? &enter : NULL,
        terminateSimulation != NULL ? &terminate : NULL);
    if (status <= SR800_STATUS_WARNING) {
        *enterEventMode = enter ? fmi2True : fmi2False;
        *terminateSimulation = terminate ? fmi2True : fmi2False;
    }
    return OUT(c, status);
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    return OUT(c, sr800_set_time(C(c), "fmi2SetTime", time));
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    return OUT(c, sr800_set_continuous_states(C(c), "fmi2SetContinuousStates", x, nx));
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    return OUT(c, sr800_get_derivatives(C(c), "fmi2GetDerivatives", derivatives, nx));
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real indicators[], size_t ni)
{
    return OUT(c, sr800_get_event_indicators(C(c), "fmi2GetEventIndicators", indicators, ni));
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    return OUT(c, sr800_get_continuous_states(C(c), "fmi2GetContinuousStates", x, nx));
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    return OUT(c, sr800_get_nominals(C(c), "fmi2GetNominalsOfContinuousStates", x_nominal, nx));
}

/* --- co-simulation --- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    (void)vr;
    (void)order;
    (void)value;
    return OUT(c, sr800_input_derivatives(C(c), "fmi2SetRealInputDerivatives", nvr));
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[], fmi2Real value[])
{
    (void)vr;
    (void)order;
    (void)value;
    return OUT(c, sr800_output_derivatives(C(c), "fmi2GetRealOutputDerivatives", nvr));
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    return OUT(c, sr800_do_step(C(c), "fmi2DoStep", currentCommunicationPoint,
                           communicationStepSize));
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    return OUT(c, sr800_cancel_step(C(c), "fmi2CancelStep"));
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    if (s != fmi2DoStepStatus) {
        return OUT(c, sr800_no_such_status(C(c), "fmi2GetStatus", "a", (int)s));
    }
    Sr800Status step = SR800_STATUS_OK;
    const Sr800Status status = sr800_step_status(C(c), "fmi2GetStatus",
                                                 value != NULL ? &step : NULL);
    if (status == SR800_STATUS_OK) {
        *value = S(step);
    }
    return OUT(c, status);
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    if (s != fmi2LastSuccessfulTime) {
        return OUT(c, sr800_no_such_status(C(c), "fmi2GetRealStatus", "a Real", (int)s));
    }
    return OUT(c, sr800_last_successful_time(C(c), "fmi2GetRealStatus", value));
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)value;
    return OUT(c, sr800_no_such_status(C(c), "fmi2GetIntegerStatus", "an Integer", (int)s));
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    if (s != fmi2Terminated) {
        return OUT(c, sr800_no_such_status(C(c), "fmi2GetBooleanStatus", "a Boolean", (int)s));
    }
    int terminated = 0;
    const Sr800Status status = sr800_terminated_status(C(c), "fmi2GetBooleanStatus",
                                                       value != NULL ? &terminated : NULL);
    if (status == SR800_STATUS_OK) {
        *value = terminated ? fmi2True : fmi2False;
    }
    return OUT(c, status);
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    if (s != fmi2PendingStatus) {
        return OUT(c, sr800_no_such_status(C(c), "fmi2GetStringStatus", "a String", (int)s));
    }
    return OUT(c, sr800_pending_status(C(c), "fmi2GetStringStatus", value));
}
