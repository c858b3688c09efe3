/* Co-simulation, for any FMI version: doStep over the hybrid RK4 integrator, step status. */
#include <math.h>

#include "sr800_instance.h"

/* How far the master's communication point may drift from the FMU's time (relative). */
#define TIME_MATCH_TOLERANCE 1e-9
#define STATUS_STATES (SR800_ST_STEP_COMPLETE | SR800_ST_STEP_FAILED | SR800_ST_TERMINATED)

static Sr800Status check_cosim(Sr800Instance *c, const char *fn, unsigned allowed)
{
    return sr800_check_interface(c, fn, SR800_CO_SIMULATION, allowed);
}

Sr800Status sr800_do_step(Sr800Instance *c, const char *fn, double t, double h)
{
    if (check_cosim(c, fn, SR800_ST_STEP_COMPLETE) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    Sr800HybridState *s = &c->core.hybrid;
    if (!(h > 0.0) || !isfinite(h)) {
        sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR,
                  "%s: communicationStepSize = %g must be finite and > 0", fn, h);
        return SR800_STATUS_ERROR;
    }
    const double drift = fabs(t - s->time);
    if (!(drift <= TIME_MATCH_TOLERANCE * fmax(1.0, fabs(s->time)))) {
        sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR,
                  "%s: currentCommunicationPoint = %.17g but the FMU is at t = %.17g", fn, t,
                  s->time);
        return SR800_STATUS_ERROR;
    }
    const double t_end = t + h;
    if (!isfinite(t_end)) {
        sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR,
                  "%s: the step from t = %.17g by %g ends at %g, not a finite time", fn, t, h,
                  t_end);
        return SR800_STATUS_ERROR;
    }
    /* Refusals of a valid step the FMU will not do: nothing is done, the state stays at t
     * (fmi2LastSuccessfulTime), and the instance is StepFailed as after any discard. */
    if (!(t_end > t)) {
        sr800_log(c, SR800_STATUS_DISCARD, SR800_LOG_DISCARD,
                  "%s: communicationStepSize = %g does not advance the time at t = %.17g "
                  "(below its resolution); refused", fn, h, t);
        c->core.machine_state = SR800_ST_STEP_FAILED;
        return SR800_STATUS_DISCARD;
    }
    const double substeps = sr800_substeps_needed(c->core.v, t, t_end);
    if (!(substeps <= SR800_MAX_SUBSTEPS)) {
        char from[32], to[32];
        sr800_format_real(from, t);
        sr800_format_real(to, t_end);
        sr800_log(c, SR800_STATUS_DISCARD, SR800_LOG_DISCARD,
                  "%s: the step from t = %s to %s needs %.*g substeps of at most "
                  "h_internal = %g s; one call does at most %d (shorten the step or raise "
                  "h_internal); refused", fn, from, to, substeps < 1e15 ? 15 : 3, substeps,
                  c->core.v[SR800_VR_h_internal], SR800_MAX_SUBSTEPS);
        c->core.machine_state = SR800_ST_STEP_FAILED;
        return SR800_STATUS_DISCARD;
    }
    /* the master's clock is the one steps must land on */
    s->time = t;
    const double tau[2] = {c->core.v[SR800_VR_tau1], c->core.v[SR800_VR_tau2]};
    Sr800EventSink sink = sr800_event_sink(c);
    const Sr800Result res = sr800_advance(c->core.v, s, tau, t_end, &sink);
    c->core.last_successful_time = s->time;
    if (res != SR800_OK) {
        sr800_log_failure(c, SR800_STATUS_DISCARD, fn, res);
        c->core.machine_state = SR800_ST_STEP_FAILED;
        return SR800_STATUS_DISCARD;
    }
    return SR800_STATUS_OK;
}

Sr800Status sr800_cancel_step(Sr800Instance *c, const char *fn)
{
    if (check_cosim(c, fn, SR800_ST_NOT_ERROR) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR,
              "%s: doStep is synchronous, there is no step to cancel", fn);
    return SR800_STATUS_ERROR;
}

Sr800Status sr800_input_derivatives(Sr800Instance *c, const char *fn, size_t n)
{
    if (check_cosim(c, fn, SR800_ST_INSTANTIATED | SR800_ST_INIT | SR800_ST_STEP_COMPLETE) !=
        SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    if (n == 0) {
        return SR800_STATUS_OK;
    }
    sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR,
              "%s: inputs are held constant (canInterpolateInputs is false)", fn);
    return SR800_STATUS_ERROR;
}

Sr800Status sr800_output_derivatives(Sr800Instance *c, const char *fn, size_t n)
{
    if (check_cosim(c, fn, SR800_ST_ANY) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    if (n == 0) {
        return SR800_STATUS_OK;
    }
    sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR,
              "%s: not provided (maxOutputDerivativeOrder is 0)", fn);
    return SR800_STATUS_ERROR;
}

static Sr800Status check_status_query(Sr800Instance *c, const char *fn, const void *value)
{
    if (check_cosim(c, fn, STATUS_STATES) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "value", value, 1) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    return SR800_STATUS_OK;
}

Sr800Status sr800_step_status(Sr800Instance *c, const char *fn, Sr800Status *value)
{
    if (check_status_query(c, fn, value) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    *value = c->core.machine_state == SR800_ST_STEP_FAILED ? SR800_STATUS_DISCARD
                                                           : SR800_STATUS_OK;
    return SR800_STATUS_OK;
}

Sr800Status sr800_last_successful_time(Sr800Instance *c, const char *fn, double *value)
{
    if (check_status_query(c, fn, value) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    *value = c->core.last_successful_time;
    return SR800_STATUS_OK;
}

Sr800Status sr800_terminated_status(Sr800Instance *c, const char *fn, int *value)
{
    if (check_status_query(c, fn, value) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    *value = 0; /* the FMU never asks to stop the simulation */
    return SR800_STATUS_OK;
}

Sr800Status sr800_pending_status(Sr800Instance *c, const char *fn, const char **value)
{
    if (check_status_query(c, fn, value) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    *value = "";
    return SR800_STATUS_OK;
}

Sr800Status sr800_no_such_status(Sr800Instance *c, const char *fn, const char *type, int kind)
{
    if (check_cosim(c, fn, STATUS_STATES) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR, "%s: status kind %d is not %s status", fn,
              kind, type);
    return SR800_STATUS_ERROR;
}
