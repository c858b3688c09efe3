/* FMI 2.0 co-simulation functions: doStep over the hybrid RK4 integrator, and step status. */
#include <math.h>

#include "sr800_instance.h"

/* How far the master's communication point may drift from the FMU's time (relative). */
#define TIME_MATCH_TOLERANCE 1e-9

static fmi2Status check_cosim(Sr800Instance *c, const char *function, unsigned allowed)
{
    return sr800_check_interface(c, function, fmi2CoSimulation, allowed);
}

fmi2Status fmi2DoStep(fmi2Component component, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Sr800Instance *c = component;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (check_cosim(c, "fmi2DoStep", SR800_ST_STEP_COMPLETE) != fmi2OK) {
        return fmi2Error;
    }
    Sr800HybridState *s = &c->core.hybrid;
    if (!(communicationStepSize > 0.0) || !isfinite(communicationStepSize)) {
        sr800_log(c, fmi2Error, SR800_LOG_ERROR,
                  "fmi2DoStep: communicationStepSize = %g must be finite and > 0",
                  communicationStepSize);
        return fmi2Error;
    }
    const double drift = fabs(currentCommunicationPoint - s->time);
    if (!(drift <= TIME_MATCH_TOLERANCE * fmax(1.0, fabs(s->time)))) {
        sr800_log(c, fmi2Error, SR800_LOG_ERROR,
                  "fmi2DoStep: currentCommunicationPoint = %.17g but the FMU is at t = %.17g",
                  currentCommunicationPoint, s->time);
        return fmi2Error;
    }
    /* the master's clock is the one steps must land on */
    s->time = currentCommunicationPoint;
    const double tau[2] = {c->core.v[SR800_VR_tau1], c->core.v[SR800_VR_tau2]};
    Sr800EventSink sink = sr800_event_sink(c);
    const Sr800Result res = sr800_advance(c->core.v, s, tau,
                                          currentCommunicationPoint + communicationStepSize,
                                          &sink);
    c->core.last_successful_time = s->time;
    if (res != SR800_OK) {
        sr800_log_failure(c, fmi2Discard, "fmi2DoStep", res);
        c->core.machine_state = SR800_ST_STEP_FAILED;
        return fmi2Discard;
    }
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component component)
{
    Sr800Instance *c = component;
    if (check_cosim(c, "fmi2CancelStep", SR800_ST_ANY) != fmi2OK) {
        return fmi2Error;
    }
    sr800_log(c, fmi2Error, SR800_LOG_ERROR,
              "fmi2CancelStep: doStep is synchronous, there is no step to cancel");
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component component, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    Sr800Instance *c = component;
    (void)vr;
    (void)order;
    (void)value;
    if (check_cosim(c, "fmi2SetRealInputDerivatives", SR800_ST_ANY) != fmi2OK) {
        return fmi2Error;
    }
    if (nvr == 0) {
        return fmi2OK;
    }
    sr800_log(c, fmi2Error, SR800_LOG_ERROR,
              "fmi2SetRealInputDerivatives: inputs are held constant (canInterpolateInputs is "
              "false)");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component component, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[], fmi2Real value[])
{
    Sr800Instance *c = component;
    (void)vr;
    (void)order;
    (void)value;
    if (check_cosim(c, "fmi2GetRealOutputDerivatives", SR800_ST_ANY) != fmi2OK) {
        return fmi2Error;
    }
    if (nvr == 0) {
        return fmi2OK;
    }
    sr800_log(c, fmi2Error, SR800_LOG_ERROR,
              "fmi2GetRealOutputDerivatives: not provided (maxOutputDerivativeOrder is 0)");
    return fmi2Error;
}

#define STATUS_STATES (SR800_ST_STEP_COMPLETE | SR800_ST_STEP_FAILED | SR800_ST_TERMINATED)

fmi2Status fmi2GetStatus(fmi2Component component, const fmi2StatusKind s, fmi2Status *value)
{
    Sr800Instance *c = component;
    if (check_cosim(c, "fmi2GetStatus", STATUS_STATES) != fmi2OK ||
        sr800_check_array(c, "fmi2GetStatus", "value", value, 1) != fmi2OK) {
        return fmi2Error;
    }
    if (s == fmi2DoStepStatus) {
        *value = c->core.machine_state == SR800_ST_STEP_FAILED ? fmi2Discard : fmi2OK;
        return fmi2OK;
    }
    sr800_log(c, fmi2Error, SR800_LOG_ERROR, "fmi2GetStatus: status kind %d is not a status",
              (int)s);
    return fmi2Error;
}

fmi2Status fmi2GetRealStatus(fmi2Component component, const fmi2StatusKind s, fmi2Real *value)
{
    Sr800Instance *c = component;
    if (check_cosim(c, "fmi2GetRealStatus", STATUS_STATES) != fmi2OK ||
        sr800_check_array(c, "fmi2GetRealStatus", "value", value, 1) != fmi2OK) {
        return fmi2Error;
    }
    if (s == fmi2LastSuccessfulTime) {
        *value = c->core.last_successful_time;
        return fmi2OK;
    }
    sr800_log(c, fmi2Error, SR800_LOG_ERROR,
              "fmi2GetRealStatus: status kind %d is not a Real status", (int)s);
    return fmi2Error;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component component, const fmi2StatusKind s,
                                fmi2Integer *value)
{
    Sr800Instance *c = component;
    (void)value;
    if (check_cosim(c, "fmi2GetIntegerStatus", STATUS_STATES) != fmi2OK) {
        return fmi2Error;
    }
    sr800_log(c, fmi2Error, SR800_LOG_ERROR,
              "fmi2GetIntegerStatus: status kind %d is not an Integer status", (int)s);
    return fmi2Error;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component component, const fmi2StatusKind s,
                                fmi2Boolean *value)
{
    Sr800Instance *c = component;
    if (check_cosim(c, "fmi2GetBooleanStatus", STATUS_STATES) != fmi2OK ||
        sr800_check_array(c, "fmi2GetBooleanStatus", "value", value, 1) != fmi2OK) {
        return fmi2Error;
    }
    if (s == fmi2Terminated) {
        *value = fmi2False; /* the FMU never asks to stop the simulation */
        return fmi2OK;
    }
    sr800_log(c, fmi2Error, SR800_LOG_ERROR,
              "fmi2GetBooleanStatus: status kind %d is not a Boolean status", (int)s);
    return fmi2Error;
}

fmi2Status fmi2GetStringStatus(fmi2Component component, const fmi2StatusKind s, fmi2String *value)
{
    Sr800Instance *c = component;
    if (check_cosim(c, "fmi2GetStringStatus", STATUS_STATES) != fmi2OK ||
        sr800_check_array(c, "fmi2GetStringStatus", "value", value, 1) != fmi2OK) {
        return fmi2Error;
    }
    if (s == fmi2PendingStatus) {
        *value = "";
        return fmi2OK;
    }
    sr800_log(c, fmi2Error, SR800_LOG_ERROR,
              "fmi2GetStringStatus: status kind %d is not a String status", (int)s);
    return fmi2Error;
}
