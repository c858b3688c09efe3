/* The PD controller FMU's FMI 2.0 co-simulation entry points over pd_core.c (the other functions refuse). */
#include <stdlib.h>
#include <string.h>

#include "fmi2_api.h"
#include "pd_core.h"

#ifndef PD_TOKEN
#error "PD_TOKEN (the GUID of the model description) must be defined"
#endif

/* An FMI 2.0 instance: the neutral instance first, so a pointer to one is a pointer to both. */
typedef struct {
    PdInstance base;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
} Fmi2Pd;

#define C(component) ((PdInstance *)(component))
#define S(status) ((status) == PD_OK ? fmi2OK : fmi2Error)
/* Every entry point with an instance refuses a NULL one. */
#define CHECK(component) \
    do { \
        if ((component) == NULL) { \
            return fmi2Error; \
        } \
    } while (0)

#ifndef PD_NOINSTANCE
/* The messages hold no '%' (pd_log formats them), so each goes in as the format itself;
 * the variant logformat passes the standard's way, a format and its arguments, as most
 * FMUs do (FMI 2.0, 2.1.5: the message is a printf format). */
static void emit(const PdInstance *base, int error, const char *message)
{
    const Fmi2Pd *c = (const Fmi2Pd *)base;
    if (c->logger != NULL) {
#ifdef PD_LOG_FORMAT
        c->logger(c->environment, base->name, error ? fmi2Error : fmi2OK,
                  error ? "logStatusError" : "logAll", "%s", message);
#else
        c->logger(c->environment, base->name, error ? fmi2Error : fmi2OK,
                  error ? "logStatusError" : "logAll", message);
#endif
    }
}
#endif

static fmi2Component refuse_instance(const fmi2CallbackFunctions *functions, fmi2String name,
                                     const char *why)
{
    if (functions != NULL && functions->logger != NULL) {
        functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                          why);
    }
    return NULL;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String resourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
#ifdef PD_CRASH
    abort(); /* ends the host process: what a crashing controller FMU does to its importer */
#endif
    (void)resourceLocation;
    (void)visible;
    (void)loggingOn;
#ifdef PD_NOINSTANCE
    (void)fmuType;
    (void)guid;
    return refuse_instance(functions, instanceName,
                           "fmi2Instantiate: this variant (noinstance) never instantiates");
#else
    if (instanceName == NULL || instanceName[0] == '\0') {
        return refuse_instance(functions, "?", "fmi2Instantiate: instanceName is empty");
    }
    if (fmuType != fmi2CoSimulation) {
        return refuse_instance(functions, instanceName,
                               "fmi2Instantiate: this FMU is for co-simulation only");
    }
    if (guid == NULL || strcmp(guid, PD_TOKEN) != 0) {
        return refuse_instance(functions, instanceName,
                               "fmi2Instantiate: the GUID does not match this FMU's");
    }
    Fmi2Pd *c = calloc(1, sizeof *c);
    char *name = malloc(strlen(instanceName) + 1);
    if (c == NULL || name == NULL) {
        free(c);
        free(name);
        return refuse_instance(functions, instanceName, "fmi2Instantiate: out of memory");
    }
    strcpy(name, instanceName);
    c->logger = functions != NULL ? functions->logger : NULL;
    c->environment = functions != NULL ? functions->componentEnvironment : NULL;
    pd_setup(&c->base, name, emit);
    return c;
#endif
}

void fmi2FreeInstance(fmi2Component c)
{
    if (c != NULL) {
        free(C(c)->name);
        free(c);
    }
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    (void)loggingOn;
    (void)nCategories;
    (void)categories;
    CHECK(c);
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    CHECK(c);
    if (C(c)->state.mode != PD_INSTANTIATED) {
        return S(pd_refuse(C(c), "fmi2SetupExperiment after fmi2EnterInitializationMode"));
    }
    C(c)->state.values[PD_TIME] = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    CHECK(c);
    return S(pd_enter_initialization(C(c), "fmi2EnterInitializationMode",
                                     C(c)->state.values[PD_TIME]));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    CHECK(c);
    return S(pd_exit_initialization(C(c), "fmi2ExitInitializationMode"));
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    CHECK(c);
    return S(pd_terminate(C(c), "fmi2Terminate"));
}

fmi2Status fmi2Reset(fmi2Component c)
{
    CHECK(c);
    pd_reset(C(c));
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    CHECK(c);
    return S(pd_get(C(c), "fmi2GetReal", vr, nvr, value));
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    CHECK(c);
    return S(pd_set(C(c), "fmi2SetReal", vr, nvr, value));
}

/* The switches of one type, all or none: every value is checked before any is set. */
#define SET_SWITCHES(fn, accepted, convert) \
    do { \
        CHECK(c); \
        for (size_t i = 0; i < n; ++i) { \
            if (pd_check_switch(C(c), fn, accepted, vr[i], convert(v[i])) != PD_OK) { \
                return fmi2Error; \
            } \
        } \
        for (size_t i = 0; i < n; ++i) { \
            pd_put_switch(C(c), vr[i], convert(v[i])); \
        } \
        return fmi2OK; \
    } while (0)
#define GET_SWITCHES(fn, accepted, type) \
    do { \
        CHECK(c); \
        for (size_t i = 0; i < n; ++i) { \
            long long value; \
            if (pd_get_switch(C(c), fn, accepted, vr[i], &value) != PD_OK) { \
                return fmi2Error; \
            } \
            v[i] = (type)value; \
        } \
        return fmi2OK; \
    } while (0)
#define AS_INTEGER(x) ((long long)(x))
#define AS_BOOLEAN(x) ((long long)((x) != fmi2False))
/* FMI 2.0 sets an enumeration with fmi2SetInteger: mode and law share it. */
#define INTEGERS (PD_SWITCH(PD_MODE) | PD_SWITCH(PD_LAW))

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[])
{
    SET_SWITCHES("fmi2SetInteger", INTEGERS, AS_INTEGER);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[])
{
    SET_SWITCHES("fmi2SetBoolean", PD_SWITCH(PD_USE_KV), AS_BOOLEAN);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[])
{
    GET_SWITCHES("fmi2GetInteger", INTEGERS, fmi2Integer);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[])
{
    GET_SWITCHES("fmi2GetBoolean", PD_SWITCH(PD_USE_KV), fmi2Boolean);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    CHECK(c);
    return S(pd_get_state(C(c), "fmi2GetFMUstate", state));
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    CHECK(c);
    return S(pd_set_state(C(c), "fmi2SetFMUstate", state));
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    CHECK(c);
    return S(pd_free_state(C(c), "fmi2FreeFMUstate", state));
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK(c);
    return S(pd_do_step(C(c), "fmi2DoStep", currentCommunicationPoint, communicationStepSize));
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    CHECK(c);
    if (s != fmi2LastSuccessfulTime || value == NULL) {
        return S(pd_refuse(C(c), "fmi2GetRealStatus of anything but fmi2LastSuccessfulTime"));
    }
    *value = C(c)->state.values[PD_TIME];
    return fmi2OK;
}

/* The functions of features this FMU does not have: each refuses, its arguments unused. */
#pragma GCC diagnostic ignored "-Wunused-parameter"
#define REFUSE(name, params) \
    fmi2Status name params \
    { \
        CHECK(c); \
        return S(pd_refuse(C(c), #name)); \
    }

typedef const fmi2ValueReference Vrs[];
REFUSE(fmi2GetString, (fmi2Component c, Vrs vr, size_t n, fmi2String v[]))
REFUSE(fmi2SetString, (fmi2Component c, Vrs vr, size_t n, const fmi2String v[]))
REFUSE(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate s, size_t *n))
REFUSE(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n))
REFUSE(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte b[], size_t n,
                                 fmi2FMUstate *s))
#ifdef PD_DIRECTIONAL
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, Vrs z, size_t nz, Vrs u, size_t nu,
                                        const fmi2Real dv[], fmi2Real df[])
{
    CHECK(c);
    return S(pd_directional(C(c), "fmi2GetDirectionalDerivative", z, nz, u, nu, dv, df));
}
#else
REFUSE(fmi2GetDirectionalDerivative, (fmi2Component c, Vrs u, size_t nu, Vrs z, size_t nz,
                                      const fmi2Real dv[], fmi2Real df[]))
#endif
REFUSE(fmi2EnterEventMode, (fmi2Component c))
REFUSE(fmi2NewDiscreteStates, (fmi2Component c, fmi2EventInfo *info))
REFUSE(fmi2EnterContinuousTimeMode, (fmi2Component c))
REFUSE(fmi2CompletedIntegratorStep, (fmi2Component c, fmi2Boolean n, fmi2Boolean *e,
                                     fmi2Boolean *t))
REFUSE(fmi2SetTime, (fmi2Component c, fmi2Real t))
REFUSE(fmi2SetContinuousStates, (fmi2Component c, const fmi2Real x[], size_t n))
REFUSE(fmi2GetDerivatives, (fmi2Component c, fmi2Real dx[], size_t n))
REFUSE(fmi2GetEventIndicators, (fmi2Component c, fmi2Real z[], size_t n))
REFUSE(fmi2GetContinuousStates, (fmi2Component c, fmi2Real x[], size_t n))
REFUSE(fmi2GetNominalsOfContinuousStates, (fmi2Component c, fmi2Real x[], size_t n))
REFUSE(fmi2SetRealInputDerivatives, (fmi2Component c, Vrs vr, size_t n, const fmi2Integer o[],
                                     const fmi2Real v[]))
REFUSE(fmi2GetRealOutputDerivatives, (fmi2Component c, Vrs vr, size_t n, const fmi2Integer o[],
                                      fmi2Real v[]))
REFUSE(fmi2CancelStep, (fmi2Component c))
REFUSE(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Status *v))
REFUSE(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Integer *v))
REFUSE(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v))
REFUSE(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind s, fmi2String *v))
