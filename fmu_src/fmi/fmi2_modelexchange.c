/* FMI 2.0 model-exchange functions: states, derivatives, friction event indicators, events. */
#include <math.h>

#include "sr800_instance.h"

/* A solver stops on a velocity root only to within its tolerance; closer than this is rest. */
#define VELOCITY_ROOT_TOLERANCE 1e-9
#define DERIVATIVE_STATES (SR800_ST_INIT | SR800_ST_EVENT | SR800_ST_CONTINUOUS | \
                           SR800_ST_TERMINATED)

static fmi2Status check_me(Sr800Instance *c, const char *function, unsigned allowed)
{
    return sr800_check_interface(c, function, fmi2ModelExchange, allowed);
}

static fmi2Status check_count(Sr800Instance *c, const char *function, const void *p, size_t n,
                              size_t expected)
{
    if (sr800_check_array(c, function, "array", p, n) != fmi2OK) {
        return fmi2Error;
    }
    if (n != expected) {
        sr800_log(c, fmi2Error, SR800_LOG_ERROR, "%s: n = %zu but the FMU has %zu", function, n,
                  expected);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2EnterEventMode(fmi2Component component)
{
    Sr800Instance *c = component;
    if (check_me(c, "fmi2EnterEventMode", SR800_ST_ANY) != fmi2OK) {
        return fmi2Error;
    }
    return sr800_transition(c, "fmi2EnterEventMode", SR800_ST_EVENT | SR800_ST_CONTINUOUS,
                            SR800_ST_EVENT);
}

fmi2Status fmi2NewDiscreteStates(fmi2Component component, fmi2EventInfo *info)
{
    Sr800Instance *c = component;
    if (check_me(c, "fmi2NewDiscreteStates", SR800_ST_EVENT) != fmi2OK ||
        sr800_check_array(c, "fmi2NewDiscreteStates", "fmi2eventInfo", info, 1) != fmi2OK) {
        return fmi2Error;
    }
    Sr800HybridState *s = &c->core.hybrid;
    const double tau[2] = {c->core.v[SR800_VR_tau1], c->core.v[SR800_VR_tau2]};
    Sr800EventSink sink = sr800_event_sink(c);
    const int was_perturbed = s->perturbed;
    int changed = 0;
    const Sr800Result res = sr800_handle_state_event(c->core.v, s, tau, VELOCITY_ROOT_TOLERANCE,
                                                     &changed, &sink);
    if (res != SR800_OK) {
        sr800_log_failure(c, fmi2Error, "fmi2NewDiscreteStates", res);
        return fmi2Error;
    }
    if (s->perturbed && !was_perturbed) {
        sr800_log(c, fmi2OK, SR800_LOG_EVENTS, "t = %.17g: FP = %g in force from now", s->time,
                  c->core.v[SR800_VR_FP]);
    }
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = changed ? fmi2True : fmi2False;
    info->nextEventTimeDefined = s->perturbed ? fmi2False : fmi2True;
    info->nextEventTime = s->perturbed ? 0.0 : c->core.v[SR800_VR_t_perturb];
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component component)
{
    Sr800Instance *c = component;
    if (check_me(c, "fmi2EnterContinuousTimeMode", SR800_ST_ANY) != fmi2OK) {
        return fmi2Error;
    }
    return sr800_transition(c, "fmi2EnterContinuousTimeMode", SR800_ST_EVENT,
                            SR800_ST_CONTINUOUS);
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component component,
                                       fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation)
{
    Sr800Instance *c = component;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (check_me(c, "fmi2CompletedIntegratorStep", SR800_ST_CONTINUOUS) != fmi2OK ||
        sr800_check_array(c, "fmi2CompletedIntegratorStep", "enterEventMode", enterEventMode,
                          1) != fmi2OK ||
        sr800_check_array(c, "fmi2CompletedIntegratorStep", "terminateSimulation",
                          terminateSimulation, 1) != fmi2OK) {
        return fmi2Error;
    }
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    c->core.last_successful_time = c->core.hybrid.time;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component component, fmi2Real time)
{
    Sr800Instance *c = component;
    if (check_me(c, "fmi2SetTime", SR800_ST_EVENT | SR800_ST_CONTINUOUS) != fmi2OK) {
        return fmi2Error;
    }
    if (!isfinite(time)) {
        sr800_log(c, fmi2Error, SR800_LOG_ERROR, "fmi2SetTime: time = %g is not finite", time);
        return fmi2Error;
    }
    c->core.hybrid.time = time;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component component, const fmi2Real x[], size_t nx)
{
    Sr800Instance *c = component;
    const char *fn = "fmi2SetContinuousStates";
    if (check_me(c, fn, SR800_ST_EVENT | SR800_ST_CONTINUOUS) != fmi2OK ||
        check_count(c, fn, x, nx, 4) != fmi2OK) {
        return fmi2Error;
    }
    for (size_t i = 0; i < nx; ++i) {
        if (!isfinite(x[i])) {
            sr800_log(c, fmi2Error, SR800_LOG_ERROR, "%s: %s = %g is not finite; rejected", fn,
                      sr800_variables[SR800_VR_q1 + i].name, x[i]);
            return fmi2Error;
        }
    }
    for (size_t i = 0; i < nx; ++i) {
        c->core.hybrid.x[i] = x[i];
    }
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component component, fmi2Real derivatives[], size_t nx)
{
    Sr800Instance *c = component;
    const char *fn = "fmi2GetDerivatives";
    if (check_me(c, fn, DERIVATIVE_STATES) != fmi2OK ||
        check_count(c, fn, derivatives, nx, 4) != fmi2OK) {
        return fmi2Error;
    }
    const Sr800Model m = sr800_model_at(c->core.v, &c->core.hybrid);
    const double tau[2] = {c->core.v[SR800_VR_tau1], c->core.v[SR800_VR_tau2]};
    const Sr800Result res = sr800_derivatives(&m, c->core.hybrid.mode, c->core.hybrid.x, tau,
                                              derivatives);
    if (res != SR800_OK) {
        sr800_log_failure(c, fmi2Discard, fn, res);
        return fmi2Discard;
    }
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component component, fmi2Real indicators[], size_t ni)
{
    Sr800Instance *c = component;
    const char *fn = "fmi2GetEventIndicators";
    if (check_me(c, fn, DERIVATIVE_STATES) != fmi2OK ||
        check_count(c, fn, indicators, ni, SR800_NUM_EVENT_INDICATORS) != fmi2OK) {
        return fmi2Error;
    }
    const Sr800Model m = sr800_model_at(c->core.v, &c->core.hybrid);
    const double tau[2] = {c->core.v[SR800_VR_tau1], c->core.v[SR800_VR_tau2]};
    const Sr800Result res = sr800_indicators(&m, c->core.hybrid.mode, c->core.hybrid.x, tau,
                                             indicators);
    if (res != SR800_OK) {
        sr800_log_failure(c, fmi2Discard, fn, res);
        return fmi2Discard;
    }
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component component, fmi2Real x[], size_t nx)
{
    Sr800Instance *c = component;
    const char *fn = "fmi2GetContinuousStates";
    if (check_me(c, fn, DERIVATIVE_STATES) != fmi2OK || check_count(c, fn, x, nx, 4) != fmi2OK) {
        return fmi2Error;
    }
    for (size_t i = 0; i < nx; ++i) {
        x[i] = c->core.hybrid.x[i];
    }
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component component, fmi2Real x_nominal[],
                                             size_t nx)
{
    Sr800Instance *c = component;
    const char *fn = "fmi2GetNominalsOfContinuousStates";
    if (check_me(c, fn, SR800_ST_ANY) != fmi2OK ||
        check_count(c, fn, x_nominal, nx, 4) != fmi2OK) {
        return fmi2Error;
    }
    for (size_t i = 0; i < nx; ++i) {
        x_nominal[i] = 1.0;
    }
    return fmi2OK;
}
