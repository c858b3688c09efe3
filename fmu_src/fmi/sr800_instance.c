/* The FMU instance, independent of the FMI version: logging, call-sequence state machine,
 * lifecycle (instantiate, initialise, terminate, reset). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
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

Sr800Status sr800_outcome(Sr800Instance *c, Sr800Status status)
{
    if (c != NULL && status >= SR800_STATUS_ERROR) {
        c->core.machine_state = SR800_ST_ERROR;
    }
    return status;
}

void sr800_format_real(char out[32], double x)
{
    for (int digits = 15; digits <= 17; ++digits) {
        snprintf(out, 32, "%.*g", digits, x);
        if (strtod(out, NULL) == x) {
            return;
        }
    }
}

void sr800_log(const Sr800Instance *c, Sr800Status status, unsigned category, const char *fmt,
               ...)
{
    const int always = category == SR800_LOG_ERROR || category == SR800_LOG_DISCARD;
    if (c == NULL || c->emit == NULL) {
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
    c->emit(c, status, category_names[index], message);
}

Sr800Status sr800_check_state(Sr800Instance *c, const char *fn, unsigned allowed)
{
    if (c == NULL) {
        return SR800_STATUS_ERROR;
    }
    if ((unsigned)c->core.machine_state & allowed) {
        return SR800_STATUS_OK;
    }
    if (c->core.machine_state == SR800_ST_ERROR) {
        sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR,
                  "%s: the instance is in the error state (an earlier call returned an error); "
                  "only the get functions, restoring an FMU state, reset and free are allowed",
                  fn);
    } else {
        sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR, "%s must not be called in state %s",
                  fn, sr800_state_name((unsigned)c->core.machine_state));
    }
    return SR800_STATUS_ERROR;
}

static const char *interface_name(Sr800Interface interface)
{
    return interface == SR800_CO_SIMULATION ? "co-simulation" : "model-exchange";
}

Sr800Status sr800_check_interface(Sr800Instance *c, const char *fn, Sr800Interface interface,
                                  unsigned allowed)
{
    if (c != NULL && c->interface != interface) {
        sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR,
                  "%s is a %s function; this instance is %s", fn, interface_name(interface),
                  c->interface == SR800_CO_SIMULATION ? "co-simulation" : "model exchange");
        return SR800_STATUS_ERROR;
    }
    return sr800_check_state(c, fn, allowed);
}

/* Move `c` to state `to` when it is in one of `allowed`; else an error with one log line. */
static Sr800Status transition(Sr800Instance *c, const char *fn, unsigned allowed,
                              Sr800MachineState to)
{
    if (sr800_check_state(c, fn, allowed) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    c->core.machine_state = to;
    return SR800_STATUS_OK;
}

Sr800Status sr800_check_array(const Sr800Instance *c, const char *fn, const char *arg,
                              const void *p, size_t n)
{
    if (p == NULL && n > 0) {
        sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR, "%s: argument %s is NULL (n = %zu)",
                  fn, arg, n);
        return SR800_STATUS_ERROR;
    }
    return SR800_STATUS_OK;
}

static void event_hook(void *context, double time, int joint, int from, int to)
{
    static const char *const mode_names[] = {"sliding -", "stuck", "sliding +"};
    sr800_log((const Sr800Instance *)context, SR800_STATUS_OK, SR800_LOG_EVENTS,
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

void sr800_log_failure(const Sr800Instance *c, Sr800Status status, const char *what,
                       Sr800Result res)
{
    const Sr800HybridState *s = &c->core.hybrid;
    const unsigned category = status == SR800_STATUS_DISCARD ? SR800_LOG_DISCARD
                                                             : SR800_LOG_ERROR;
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
    case SR800_EVENT_LIMIT: {
        /* a guard the decision rule should never reach: say what it decided on */
        const Sr800Model m = sr800_model_at(c->core.v, s);
        const double tau[2] = {c->core.v[SR800_VR_tau1], c->core.v[SR800_VR_tau2]};
        double hold[2] = {NAN, NAN}, qdd[2] = {NAN, NAN}, unused[2];
        sr800_holding_torques(&m, s->mode, s->x, tau, hold);
        sr800_accelerations(&m, s->mode, s->x, tau, qdd, unused);
        sr800_log(c, status, category,
                  "%s: friction modes keep switching at t = %.17g without time advancing "
                  "(modes %d, %d; holding torques %.17g, %.17g N.m; accelerations %.17g, "
                  "%.17g rad/s2; fc %.17g, %.17g N.m)", what, s->time, s->mode[0], s->mode[1],
                  hold[0], hold[1], qdd[0], qdd[1], c->core.v[SR800_VR_fc1],
                  c->core.v[SR800_VR_fc2]);
        break;
    }
    case SR800_WORK_LIMIT:
        sr800_log(c, status, category,
                  "%s: locating friction switches took more than %d RK4 steps in one call "
                  "(the limit); stopped at t = %.17g", what, SR800_MAX_SWITCH_WORK, s->time);
        break;
    default:
        break;
    }
}

static void set_start_values(Sr800Core *core, Sr800Interface interface)
{
    memset(core, 0, sizeof *core);
    core->interface = (int32_t)interface;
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

void sr800_instance_setup(Sr800Instance *c, Sr800Interface interface, const char *name,
                          int logging_on)
{
    c->interface = interface;
    c->name = name;
    c->logging_on = logging_on;
    c->categories = SR800_LOG_ALL;
    set_start_values(&c->core, interface);
}

Sr800Status sr800_set_debug_logging(Sr800Instance *c, const char *fn, int logging_on,
                                    size_t n, const char *const categories[])
{
    if (sr800_check_state(c, fn, SR800_ST_ANY) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "categories", categories, n) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    unsigned mask = 0;
    for (size_t i = 0; i < n; ++i) {
        unsigned bit = 0;
        for (unsigned k = 0; k < 5; ++k) {
            if (categories[i] != NULL && strcmp(categories[i], category_names[k]) == 0) {
                bit = k < 4 ? 1u << k : SR800_LOG_ALL;
            }
        }
        if (bit == 0) {
            sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR, "%s: unknown log category '%s'",
                      fn, categories[i] ? categories[i] : "(null)");
            return SR800_STATUS_ERROR;
        }
        mask |= bit;
    }
    c->logging_on = logging_on;
    c->categories = n == 0 ? SR800_LOG_ALL : mask;
    return SR800_STATUS_OK;
}

Sr800Status sr800_setup_experiment(Sr800Instance *c, const char *fn, double start_time,
                                   int stop_time_defined, double stop_time)
{
    if (sr800_check_state(c, fn, SR800_ST_INSTANTIATED) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    if (!isfinite(start_time) || (stop_time_defined && !(stop_time >= start_time))) {
        sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR,
                  "%s: startTime = %g, stopTime = %g is not a valid interval", fn, start_time,
                  stop_time);
        return SR800_STATUS_ERROR;
    }
    c->core.hybrid.time = start_time;
    c->core.last_successful_time = start_time;
    return SR800_STATUS_OK;
}

Sr800Status sr800_enter_initialization(Sr800Instance *c, const char *fn)
{
    return transition(c, fn, SR800_ST_INSTANTIATED, SR800_ST_INIT);
}

Sr800Status sr800_exit_initialization(Sr800Instance *c, const char *fn)
{
    if (sr800_check_state(c, fn, SR800_ST_INIT) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    const double tau[2] = {c->core.v[SR800_VR_tau1], c->core.v[SR800_VR_tau2]};
    Sr800EventSink sink = sr800_event_sink(c);
    const Sr800Result res = sr800_refresh_modes(c->core.v, &c->core.hybrid, tau, &sink);
    if (res != SR800_OK) {
        sr800_log_failure(c, SR800_STATUS_ERROR, fn, res);
        return SR800_STATUS_ERROR;
    }
    c->core.last_successful_time = c->core.hybrid.time;
    c->core.machine_state = c->interface == SR800_CO_SIMULATION ? SR800_ST_STEP_COMPLETE
                                                                : SR800_ST_EVENT;
    return SR800_STATUS_OK;
}

Sr800Status sr800_terminate(Sr800Instance *c, const char *fn)
{
    return transition(c, fn, SR800_ST_RUNNING, SR800_ST_TERMINATED);
}

Sr800Status sr800_reset(Sr800Instance *c, const char *fn)
{
    if (sr800_check_state(c, fn, SR800_ST_ANY) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    set_start_values(&c->core, c->interface);
    return SR800_STATUS_OK;
}
