/* Model exchange, for any FMI version: states, derivatives, friction event indicators, events. */
#include <math.h>

#include "sr800_instance.h"

#define DERIVATIVE_STATES (SR800_ST_INIT | SR800_ST_EVENT | SR800_ST_CONTINUOUS | \
                           SR800_ST_TERMINATED | SR800_ST_ERROR)

static Sr800Status check_me(Sr800Instance *c, const char *fn, unsigned allowed)
{
    return sr800_check_interface(c, fn, SR800_MODEL_EXCHANGE, allowed);
}

static Sr800Status check_count(Sr800Instance *c, const char *fn, const void *p, size_t n,
                               size_t expected)
{
    if (sr800_check_array(c, fn, "array", p, n) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    if (n != expected) {
        sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR, "%s: n = %zu but the FMU has %zu", fn,
                  n, expected);
        return SR800_STATUS_ERROR;
    }
    return SR800_STATUS_OK;
}

Sr800Status sr800_enter_event_mode(Sr800Instance *c, const char *fn)
{
    if (check_me(c, fn, SR800_ST_EVENT | SR800_ST_CONTINUOUS) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    c->core.machine_state = SR800_ST_EVENT;
    return SR800_STATUS_OK;
}

Sr800Status sr800_new_discrete_states(Sr800Instance *c, const char *fn, Sr800EventInfo *info)
{
    if (check_me(c, fn, SR800_ST_EVENT) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "eventInfo", info, 1) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    Sr800HybridState *s = &c->core.hybrid;
    const double tau[2] = {c->core.v[SR800_VR_tau1], c->core.v[SR800_VR_tau2]};
    Sr800EventSink sink = sr800_event_sink(c);
    const int was_perturbed = s->perturbed;
    const int modes_before[2] = {s->mode[0], s->mode[1]};
    int changed = 0;
    const Sr800Result res = sr800_handle_state_event(c->core.v, s, tau, &changed, &sink);
    if (res != SR800_OK) {
        sr800_log_failure(c, SR800_STATUS_ERROR, fn, res);
        return SR800_STATUS_ERROR;
    }
    if (s->perturbed != was_perturbed) {
        sr800_log(c, SR800_STATUS_OK, SR800_LOG_EVENTS, "t = %.17g: FP = %g %s (t_perturb = %g)",
                  s->time, c->core.v[SR800_VR_FP],
                  s->perturbed ? "in force from now" : "no longer in force",
                  c->core.v[SR800_VR_t_perturb]);
    }
    info->discrete_states_needed = 0;
    info->terminate = 0;
    info->nominals_changed = 0;
    /* The derivatives jump at a friction switch and where FP comes into or out of force:
     * the flag then asks every importer to restart its solver here, also when no state
     * value changed (a solver that went on would keep the old mode's solution for the
     * rest of the step it had already taken past the event). */
    info->values_changed = changed || s->perturbed != was_perturbed ||
                           s->mode[0] != modes_before[0] || s->mode[1] != modes_before[1];
    info->next_event_time_defined = !s->perturbed;
    info->next_event_time = s->perturbed ? 0.0 : c->core.v[SR800_VR_t_perturb];
    return SR800_STATUS_OK;
}

Sr800Status sr800_enter_continuous_time_mode(Sr800Instance *c, const char *fn)
{
    if (check_me(c, fn, SR800_ST_EVENT) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    c->core.machine_state = SR800_ST_CONTINUOUS;
    return SR800_STATUS_OK;
}

Sr800Status sr800_completed_integrator_step(Sr800Instance *c, const char *fn,
                                            int *enter_event_mode, int *terminate)
{
    if (check_me(c, fn, SR800_ST_CONTINUOUS) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "enterEventMode", enter_event_mode, 1) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "terminateSimulation", terminate, 1) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    *enter_event_mode = 0;
    *terminate = 0;
    c->core.last_successful_time = c->core.hybrid.time;
    return SR800_STATUS_OK;
}

Sr800Status sr800_set_time(Sr800Instance *c, const char *fn, double time)
{
    if (check_me(c, fn, SR800_ST_EVENT | SR800_ST_CONTINUOUS) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    if (!isfinite(time)) {
        sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR, "%s: time = %g is not finite", fn,
                  time);
        return SR800_STATUS_ERROR;
    }
    c->core.hybrid.time = time;
    return SR800_STATUS_OK;
}

Sr800Status sr800_set_continuous_states(Sr800Instance *c, const char *fn, const double x[],
                                        size_t n)
{
    if (check_me(c, fn, SR800_ST_EVENT | SR800_ST_CONTINUOUS) != SR800_STATUS_OK ||
        check_count(c, fn, x, n, 4) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    for (size_t i = 0; i < n; ++i) {
        if (!isfinite(x[i])) {
            /* a solver may try a smaller step: the call changes nothing */
            sr800_log(c, SR800_STATUS_DISCARD, SR800_LOG_DISCARD,
                      "%s: %s = %g is not finite; rejected", fn,
                      sr800_variables[SR800_VR_q1 + i].name, x[i]);
            return SR800_STATUS_DISCARD;
        }
    }
    for (size_t i = 0; i < n; ++i) {
        c->core.hybrid.x[i] = x[i];
    }
    return SR800_STATUS_OK;
}

Sr800Status sr800_get_derivatives(Sr800Instance *c, const char *fn, double dx[], size_t n)
{
    if (check_me(c, fn, DERIVATIVE_STATES) != SR800_STATUS_OK ||
        check_count(c, fn, dx, n, 4) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    const Sr800Model m = sr800_model_at(c->core.v, &c->core.hybrid);
    const double tau[2] = {c->core.v[SR800_VR_tau1], c->core.v[SR800_VR_tau2]};
    const Sr800Result res = sr800_derivatives(&m, c->core.hybrid.mode, c->core.hybrid.x, tau,
                                              dx);
    if (res != SR800_OK) {
        sr800_log_failure(c, SR800_STATUS_DISCARD, fn, res);
        return SR800_STATUS_DISCARD;
    }
    return SR800_STATUS_OK;
}

Sr800Status sr800_get_event_indicators(Sr800Instance *c, const char *fn, double z[], size_t n)
{
    if (check_me(c, fn, DERIVATIVE_STATES) != SR800_STATUS_OK ||
        check_count(c, fn, z, n, SR800_NUM_EVENT_INDICATORS) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    const Sr800Model m = sr800_model_at(c->core.v, &c->core.hybrid);
    const double tau[2] = {c->core.v[SR800_VR_tau1], c->core.v[SR800_VR_tau2]};
    const Sr800Result res = sr800_event_indicators(&m, c->core.hybrid.mode, c->core.hybrid.x,
                                                   tau, z);
    if (res != SR800_OK) {
        sr800_log_failure(c, SR800_STATUS_DISCARD, fn, res);
        return SR800_STATUS_DISCARD;
    }
    return SR800_STATUS_OK;
}

Sr800Status sr800_get_continuous_states(Sr800Instance *c, const char *fn, double x[],
                                        size_t n)
{
    if (check_me(c, fn, DERIVATIVE_STATES) != SR800_STATUS_OK ||
        check_count(c, fn, x, n, 4) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    for (size_t i = 0; i < n; ++i) {
        x[i] = c->core.hybrid.x[i];
    }
    return SR800_STATUS_OK;
}

Sr800Status sr800_get_nominals(Sr800Instance *c, const char *fn, double nominal[], size_t n)
{
    if (check_me(c, fn, SR800_ST_ANY) != SR800_STATUS_OK ||
        check_count(c, fn, nominal, n, 4) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    for (size_t i = 0; i < n; ++i) {
        nominal[i] = 1.0;
    }
    return SR800_STATUS_OK;
}
