/* FMI 2.0 functions shared by model exchange and co-simulation: lifecycle, values, state. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "sr800_instance.h"

static const char *const category_names[] = {
    "logEvents", "logStatusWarning", "logStatusDiscard", "logStatusError", "logAll"};

const char *sr800_state_name(unsigned state)
{
    switch (state) {
    case SR800_ST_INSTANTIATED: return "Instantiated";
    case SR800_ST_INIT: return "InitializationMode";
    case SR800_ST_STEP_COMPLETE: return "StepComplete";
    case SR800_ST_STEP_FAILED: return "StepFailed";
    case SR800_ST_EVENT: return "EventMode";
    case SR800_ST_CONTINUOUS: return "ContinuousTimeMode";
    case SR800_ST_TERMINATED: return "Terminated";
    case SR800_ST_ERROR: return "Error";
    default: return "unknown";
    }
}

void sr800_log(const Sr800Instance *c, fmi2Status status, unsigned category, const char *fmt,
               ...)
{
    static const char *const names[] = {"logEvents", "logStatusWarning", "logStatusDiscard",
                                        "logStatusError"};
    const int always = category == SR800_LOG_ERROR || category == SR800_LOG_DISCARD;
    if (c == NULL || c->logger == NULL) {
        return;
    }
    if (!always && !(c->logging_on && (c->categories & category))) {
        return;
    }
    char message[512];
    va_list args;
    va_start(args, fmt);
    vsnprintf(message, sizeof message, fmt, args);
    va_end(args);
    int index = 0;
    while (index < 3 && (1u << index) != category) {
        ++index;
    }
    /* The text goes in as the format itself, with '%' doubled: importers that format it
     * print it as written, and importers that cannot take variadic arguments (ctypes
     * callbacks) need no proxy to read it. */
    char escaped[2 * sizeof message];
    size_t n = 0;
    for (const char *p = message; *p != '\0' && n + 2 < sizeof escaped; ++p) {
        escaped[n++] = *p;
        if (*p == '%') {
            escaped[n++] = '%';
        }
    }
    escaped[n] = '\0';
    c->logger(c->environment, c->name, status, names[index], escaped);
}

fmi2Status sr800_check_state(Sr800Instance *c, const char *function, unsigned allowed)
{
    if (c == NULL) {
        return fmi2Error;
    }
    if ((unsigned)c->core.machine_state & allowed) {
        return fmi2OK;
    }
    sr800_log(c, fmi2Error, SR800_LOG_ERROR, "%s must not be called in state %s", function,
              sr800_state_name((unsigned)c->core.machine_state));
    return fmi2Error;
}

fmi2Status sr800_check_interface(Sr800Instance *c, const char *function, fmi2Type type,
                                 unsigned allowed)
{
    if (c != NULL && c->type != type) {
        sr800_log(c, fmi2Error, SR800_LOG_ERROR, "%s is a %s function; this instance is %s",
                  function, type == fmi2CoSimulation ? "co-simulation" : "model-exchange",
                  c->type == fmi2CoSimulation ? "co-simulation" : "model exchange");
        return fmi2Error;
    }
    return sr800_check_state(c, function, allowed);
}

fmi2Status sr800_transition(Sr800Instance *c, const char *function, unsigned allowed,
                            Sr800MachineState to)
{
    if (sr800_check_state(c, function, allowed) != fmi2OK) {
        return fmi2Error;
    }
    c->core.machine_state = to;
    return fmi2OK;
}

fmi2Status sr800_check_array(const Sr800Instance *c, const char *function, const char *arg,
                             const void *p, size_t n)
{
    if (p == NULL && n > 0) {
        sr800_log(c, fmi2Error, SR800_LOG_ERROR, "%s: argument %s is NULL (n = %zu)", function,
                  arg, n);
        return fmi2Error;
    }
    return fmi2OK;
}

static void event_hook(void *context, double time, int joint, int from, int to)
{
    static const char *const mode_names[] = {"sliding -", "stuck", "sliding +"};
    sr800_log((const Sr800Instance *)context, fmi2OK, SR800_LOG_EVENTS,
              "t = %.17g: joint %d switches from %s to %s", time, joint + 1,
              mode_names[from + 1], mode_names[to + 1]);
}

Sr800EventSink sr800_event_sink(Sr800Instance *c)
{
    Sr800EventSink sink;
    sink.hook = event_hook;
    sink.context = c;
    return sink;
}

void sr800_log_failure(const Sr800Instance *c, fmi2Status status, const char *what,
                       Sr800Result res)
{
    const Sr800HybridState *s = &c->core.hybrid;
    const unsigned category = status == fmi2Discard ? SR800_LOG_DISCARD : SR800_LOG_ERROR;
    const double fp = s->perturbed ? c->core.v[SR800_VR_FP] : 1.0;
    switch (res) {
    case SR800_NOT_POSITIVE_DEFINITE: {
        const Sr800Model m = sr800_model_at(c->core.v, s);
        double M[3];
        sr800_inertia(&m, s->x[1], M);
        sr800_log(c, status, category,
                  "%s: M(q) is not positive definite at t = %.9g (q2 = %.9g, FP in force = %g, "
                  "M11 = %g, det M = %g)", what, s->time, s->x[1], fp, M[0],
                  M[0] * M[2] - M[1] * M[1]);
        break;
    }
    case SR800_NOT_FINITE:
        sr800_log(c, status, category,
                  "%s: the state became non-finite after t = %.9g (last q = (%g, %g), qd = (%g, %g),"
                  " FP in force = %g)", what, s->time, s->x[0], s->x[1], s->x[2], s->x[3], fp);
        break;
    case SR800_EVENT_LIMIT:
        sr800_log(c, status, category,
                  "%s: friction modes keep switching at t = %.17g without time advancing",
                  what, s->time);
        break;
    default:
        break;
    }
}

static int is_state_vr(fmi2ValueReference vr)
{
    return vr >= SR800_VR_q1 && vr <= SR800_VR_qd2;
}

fmi2Status sr800_get_value(Sr800Instance *c, fmi2ValueReference vr, double *value)
{
    const Sr800HybridState *s = &c->core.hybrid;
    if (is_state_vr(vr)) {
        *value = s->x[vr - SR800_VR_q1];
        return fmi2OK;
    }
    if (vr == SR800_VR_x || vr == SR800_VR_y) {
        double x, y;
        sr800_forward_kinematics(c->core.v, s->x, &x, &y);
        *value = vr == SR800_VR_x ? x : y;
        return fmi2OK;
    }
    if (vr >= SR800_VR_der_q1 && vr <= SR800_VR_der_qd2) {
        const Sr800Model m = sr800_model_at(c->core.v, s);
        const double tau[2] = {c->core.v[SR800_VR_tau1], c->core.v[SR800_VR_tau2]};
        double dx[4];
        const Sr800Result res = sr800_derivatives(&m, s->mode, s->x, tau, dx);
        if (res != SR800_OK) {
            sr800_log_failure(c, fmi2Discard, "fmi2GetReal(der)", res);
            return fmi2Discard;
        }
        *value = dx[vr - SR800_VR_der_q1];
        return fmi2OK;
    }
    *value = c->core.v[vr];
    return fmi2OK;
}

static void set_start_values(Sr800Core *core)
{
    memset(core, 0, sizeof *core);
    core->magic = SR800_STATE_MAGIC;
    core->version = SR800_STATE_VERSION;
    core->size = sizeof *core;
    core->num_variables = SR800_NUM_VARIABLES;
    core->machine_state = SR800_ST_INSTANTIATED;
    for (int vr = 0; vr < SR800_NUM_VARIABLES; ++vr) {
        core->v[vr] = sr800_variables[vr].has_start ? sr800_variables[vr].start : 0.0;
    }
    for (int i = 0; i < 4; ++i) {
        core->hybrid.x[i] = core->v[SR800_VR_q1 + i];
    }
    core->hybrid.mode[0] = core->hybrid.mode[1] = SR800_STUCK;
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
    Sr800Instance probe;
    memset(&probe, 0, sizeof probe);
    probe.logger = functions->logger;
    probe.environment = functions->componentEnvironment;
    probe.name = (char *)(instanceName ? instanceName : "?");
    if (instanceName == NULL || instanceName[0] == '\0') {
        sr800_log(&probe, fmi2Error, SR800_LOG_ERROR, "fmi2Instantiate: instanceName is empty");
        return NULL;
    }
    if (guid == NULL || strcmp(guid, SR800_GUID) != 0) {
        sr800_log(&probe, fmi2Error, SR800_LOG_ERROR,
                  "fmi2Instantiate: GUID '%s' does not match this FMU's '%s'",
                  guid ? guid : "(null)", SR800_GUID);
        return NULL;
    }
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
        sr800_log(&probe, fmi2Error, SR800_LOG_ERROR, "fmi2Instantiate: unknown fmuType %d",
                  (int)fmuType);
        return NULL;
    }
    Sr800Instance *c = functions->allocateMemory(1, sizeof *c);
    const size_t name_len = strlen(instanceName) + 1;
    char *name = functions->allocateMemory(name_len, 1);
    if (c == NULL || name == NULL) {
        functions->freeMemory(c);
        functions->freeMemory(name);
        sr800_log(&probe, fmi2Error, SR800_LOG_ERROR, "fmi2Instantiate: out of memory");
        return NULL;
    }
    memcpy(name, instanceName, name_len);
    memset(c, 0, sizeof *c);
    c->type = fmuType;
    c->name = name;
    c->logger = functions->logger;
    c->allocate = functions->allocateMemory;
    c->release = functions->freeMemory;
    c->environment = functions->componentEnvironment;
    c->logging_on = loggingOn != fmi2False;
    c->categories = SR800_LOG_EVENTS | SR800_LOG_WARNING | SR800_LOG_DISCARD | SR800_LOG_ERROR;
    set_start_values(&c->core);
    return c;
}

void fmi2FreeInstance(fmi2Component component)
{
    Sr800Instance *c = component;
    if (c == NULL) {
        return;
    }
    fmi2CallbackFreeMemory release = c->release;
    release(c->name);
    release(c);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn,
                               size_t nCategories, const fmi2String categories[])
{
    Sr800Instance *c = component;
    if (sr800_check_state(c, "fmi2SetDebugLogging", SR800_ST_ANY) != fmi2OK ||
        sr800_check_array(c, "fmi2SetDebugLogging", "categories", categories, nCategories)) {
        return fmi2Error;
    }
    unsigned mask = 0;
    for (size_t i = 0; i < nCategories; ++i) {
        unsigned bit = 0;
        for (unsigned k = 0; k < 5; ++k) {
            if (categories[i] != NULL && strcmp(categories[i], category_names[k]) == 0) {
                bit = k < 4 ? 1u << k : 0xfu;
            }
        }
        if (bit == 0) {
            sr800_log(c, fmi2Error, SR800_LOG_ERROR,
                      "fmi2SetDebugLogging: unknown log category '%s'",
                      categories[i] ? categories[i] : "(null)");
            return fmi2Error;
        }
        mask |= bit;
    }
    c->logging_on = loggingOn != fmi2False;
    c->categories = nCategories == 0 ? 0xfu : mask;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component component, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Sr800Instance *c = component;
    (void)toleranceDefined;
    (void)tolerance;
    if (sr800_check_state(c, "fmi2SetupExperiment", SR800_ST_INSTANTIATED) != fmi2OK) {
        return fmi2Error;
    }
    if (!isfinite(startTime) || (stopTimeDefined && !(stopTime >= startTime))) {
        sr800_log(c, fmi2Error, SR800_LOG_ERROR,
                  "fmi2SetupExperiment: startTime = %g, stopTime = %g is not a valid interval",
                  startTime, stopTime);
        return fmi2Error;
    }
    c->core.hybrid.time = startTime;
    c->core.last_successful_time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component component)
{
    return sr800_transition(component, "fmi2EnterInitializationMode", SR800_ST_INSTANTIATED,
                            SR800_ST_INIT);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component component)
{
    Sr800Instance *c = component;
    if (sr800_check_state(c, "fmi2ExitInitializationMode", SR800_ST_INIT) != fmi2OK) {
        return fmi2Error;
    }
    const double tau[2] = {c->core.v[SR800_VR_tau1], c->core.v[SR800_VR_tau2]};
    Sr800EventSink sink = sr800_event_sink(c);
    const Sr800Result res = sr800_refresh_modes(c->core.v, &c->core.hybrid, tau, &sink);
    if (res != SR800_OK) {
        sr800_log_failure(c, fmi2Error, "fmi2ExitInitializationMode", res);
        return fmi2Error;
    }
    c->core.last_successful_time = c->core.hybrid.time;
    c->core.machine_state = c->type == fmi2CoSimulation ? SR800_ST_STEP_COMPLETE : SR800_ST_EVENT;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component component)
{
    return sr800_transition(component, "fmi2Terminate", SR800_ST_RUNNING, SR800_ST_TERMINATED);
}

fmi2Status fmi2Reset(fmi2Component component)
{
    Sr800Instance *c = component;
    if (sr800_check_state(c, "fmi2Reset", SR800_ST_ANY) != fmi2OK) {
        return fmi2Error;
    }
    set_start_values(&c->core);
    return fmi2OK;
}
