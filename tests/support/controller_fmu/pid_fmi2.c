/* A PI-D controller FMU for the tests (FMI 2.0 co-simulation): one integral state per joint, FMU states, no directional derivatives. */
#include <stdlib.h>
#include <string.h>

#include "fmi2_api.h"

#ifndef PID_TOKEN
#error "PID_TOKEN (the GUID of the model description) must be defined"
#endif

/* Value references, as tests/support/controller_fmus.py's PID_VARIABLES number them. */
enum {
    PID_UNUSED,
    PID_Q1, PID_Q2, PID_QD1, PID_QD2, PID_Q1D, PID_Q2D, PID_Q1D_DOT, PID_Q2D_DOT,
    PID_TAU1, PID_TAU2,
    PID_KP1, PID_KP2, PID_KV1, PID_KV2, PID_KI1, PID_KI2,
    PID_Z1, PID_Z2,
    PID_NVR
};

typedef enum { PID_INSTANTIATED, PID_INITIALIZATION, PID_STEPPING, PID_TERMINATED } PidMode;

/* Everything an FMU state holds; values[PID_Z1], values[PID_Z2] are the integrals. */
typedef struct {
    double values[PID_NVR];
    double time;
    PidMode mode;
} PidState;

typedef struct {
    PidState state;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
    char *name;
} Pid;

static const double START[PID_NVR] = {
    [PID_KP1] = 40.0, [PID_KP2] = 40.0, [PID_KV1] = 10.0, [PID_KV2] = 10.0,
    [PID_KI1] = 20.0, [PID_KI2] = 20.0,
};

#define P(component) ((Pid *)(component))
#define CHECK(component) \
    do { \
        if ((component) == NULL) { \
            return fmi2Error; \
        } \
    } while (0)

static fmi2Status fail(const Pid *c, const char *message)
{
    if (c->logger != NULL) {
        c->logger(c->environment, c->name, fmi2Error, "logStatusError", "%s", message);
    }
    return fmi2Error;
}

static void reset(Pid *c)
{
    memcpy(c->state.values, START, sizeof START);
    c->state.time = 0.0;
    c->state.mode = PID_INSTANTIATED;
}

/* tau = kv ed + kp e + ki z, in the order of the Python twin (tests/support/controller_fmus.py). */
static void law(const double *v, double tau[2])
{
    tau[0] = v[PID_KV1] * (v[PID_Q1D_DOT] - v[PID_QD1]) + v[PID_KP1] * (v[PID_Q1D] - v[PID_Q1])
             + v[PID_KI1] * v[PID_Z1];
    tau[1] = v[PID_KV2] * (v[PID_Q2D_DOT] - v[PID_QD2]) + v[PID_KP2] * (v[PID_Q2D] - v[PID_Q2])
             + v[PID_KI2] * v[PID_Z2];
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String resourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)resourceLocation;
    (void)visible;
    (void)loggingOn;
    if (fmuType != fmi2CoSimulation || guid == NULL || strcmp(guid, PID_TOKEN) != 0
        || instanceName == NULL) {
        return NULL;
    }
    Pid *c = calloc(1, sizeof *c);
    if (c == NULL) {
        return NULL;
    }
    c->name = malloc(strlen(instanceName) + 1);
    if (c->name == NULL) {
        free(c);
        return NULL;
    }
    strcpy(c->name, instanceName);
    c->logger = functions != NULL ? functions->logger : NULL;
    c->environment = functions != NULL ? functions->componentEnvironment : NULL;
    reset(c);
    return c;
}

void fmi2FreeInstance(fmi2Component c)
{
    if (c != NULL) {
        free(P(c)->name);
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
                               fmi2Real tolerance, fmi2Real startTime, fmi2Boolean stopTimeDefined,
                               fmi2Real stopTime)
{
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    CHECK(c);
    if (P(c)->state.mode != PID_INSTANTIATED) {
        return fail(P(c), "fmi2SetupExperiment: not allowed in this state of the instance");
    }
    P(c)->state.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    CHECK(c);
    if (P(c)->state.mode != PID_INSTANTIATED) {
        return fail(P(c), "fmi2EnterInitializationMode: not allowed in this state");
    }
    P(c)->state.mode = PID_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    CHECK(c);
    if (P(c)->state.mode != PID_INITIALIZATION) {
        return fail(P(c), "fmi2ExitInitializationMode: not allowed in this state");
    }
    P(c)->state.mode = PID_STEPPING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    CHECK(c);
    P(c)->state.mode = PID_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    CHECK(c);
    reset(P(c));
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    CHECK(c);
    double tau[2];
    law(P(c)->state.values, tau);
    for (size_t i = 0; i < nvr; ++i) {
        if (vr[i] == PID_UNUSED || vr[i] >= PID_NVR) {
            return fail(P(c), "fmi2GetReal: no variable has this value reference");
        }
        value[i] = vr[i] == PID_TAU1 ? tau[0]
                   : vr[i] == PID_TAU2 ? tau[1]
                                       : P(c)->state.values[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    CHECK(c);
    for (size_t i = 0; i < nvr; ++i) {
        const int input = vr[i] >= PID_Q1 && vr[i] <= PID_Q2D_DOT;
        const int parameter = vr[i] >= PID_KP1 && vr[i] <= PID_KI2;
        if (!input && !parameter) {
            return fail(P(c), "fmi2SetReal: value reference is not an input or a parameter");
        }
    }
    for (size_t i = 0; i < nvr; ++i) {
        P(c)->state.values[vr[i]] = value[i];
    }
    return fmi2OK;
}

/* The integral by forward Euler over the step, as the master steps a Python law's states. */
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK(c);
    PidState *s = &P(c)->state;
    if (s->mode != PID_STEPPING || !(communicationStepSize > 0.0)) {
        return fail(P(c), "fmi2DoStep: not stepping, or a step size that is not positive");
    }
    double *v = s->values;
    const double e1 = v[PID_Q1D] - v[PID_Q1], e2 = v[PID_Q2D] - v[PID_Q2];
    v[PID_Z1] = v[PID_Z1] + communicationStepSize * e1;
    v[PID_Z2] = v[PID_Z2] + communicationStepSize * e2;
    s->time = currentCommunicationPoint + communicationStepSize;
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    CHECK(c);
    PidState *copy = *state != NULL ? *state : malloc(sizeof *copy);
    if (copy == NULL) {
        return fail(P(c), "fmi2GetFMUstate: out of memory");
    }
    *copy = P(c)->state;
    *state = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    CHECK(c);
    if (state == NULL) {
        return fail(P(c), "fmi2SetFMUstate: the FMU state is NULL");
    }
    P(c)->state = *(const PidState *)state;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    CHECK(c);
    if (state != NULL) {
        free(*state);
        *state = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    CHECK(c);
    if (s != fmi2LastSuccessfulTime || value == NULL) {
        return fail(P(c), "fmi2GetRealStatus: only fmi2LastSuccessfulTime");
    }
    *value = P(c)->state.time;
    return fmi2OK;
}

/* What this FMU does not have: each refuses, its arguments unused. */
#pragma GCC diagnostic ignored "-Wunused-parameter"
#define REFUSE(name, params) \
    fmi2Status name params \
    { \
        CHECK(c); \
        return fail(P(c), #name ": not supported by this FMU"); \
    }

typedef const fmi2ValueReference Vrs[];
REFUSE(fmi2GetInteger, (fmi2Component c, Vrs vr, size_t n, fmi2Integer v[]))
REFUSE(fmi2GetBoolean, (fmi2Component c, Vrs vr, size_t n, fmi2Boolean v[]))
REFUSE(fmi2GetString, (fmi2Component c, Vrs vr, size_t n, fmi2String v[]))
REFUSE(fmi2SetInteger, (fmi2Component c, Vrs vr, size_t n, const fmi2Integer v[]))
REFUSE(fmi2SetBoolean, (fmi2Component c, Vrs vr, size_t n, const fmi2Boolean v[]))
REFUSE(fmi2SetString, (fmi2Component c, Vrs vr, size_t n, const fmi2String v[]))
REFUSE(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate s, size_t *n))
REFUSE(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n))
REFUSE(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte b[], size_t n,
                                 fmi2FMUstate *s))
REFUSE(fmi2GetDirectionalDerivative, (fmi2Component c, Vrs u, size_t nu, Vrs z, size_t nz,
                                      const fmi2Real dv[], fmi2Real df[]))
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
