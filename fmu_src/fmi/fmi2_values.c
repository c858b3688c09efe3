/* FMI 2.0 get/set of variables, directional derivatives and FMU state snapshots. */
#include <math.h>
#include <string.h>

#include "sr800_instance.h"

#define VALUE_STATES (SR800_ST_INIT | SR800_ST_RUNNING | SR800_ST_TERMINATED | SR800_ST_ERROR)
#define SNAPSHOT_STATES (SR800_ST_INSTANTIATED | SR800_ST_INIT | SR800_ST_RUNNING | \
                         SR800_ST_TERMINATED)

static fmi2Status check_vr(const Sr800Instance *c, const char *function, fmi2ValueReference vr)
{
    if (vr >= SR800_NUM_VARIABLES) {
        sr800_log(c, fmi2Error, SR800_LOG_ERROR, "%s: unknown value reference %u", function, vr);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    Sr800Instance *c = component;
    if (sr800_check_state(c, "fmi2GetReal", VALUE_STATES) != fmi2OK ||
        sr800_check_array(c, "fmi2GetReal", "vr", vr, nvr) != fmi2OK ||
        sr800_check_array(c, "fmi2GetReal", "value", value, nvr) != fmi2OK) {
        return fmi2Error;
    }
    fmi2Status status = fmi2OK;
    for (size_t i = 0; i < nvr; ++i) {
        if (check_vr(c, "fmi2GetReal", vr[i]) != fmi2OK) {
            return fmi2Error;
        }
        const fmi2Status s = sr800_get_value(c, vr[i], &value[i]);
        status = s > status ? s : status;
    }
    return status;
}

/* May variable `info` be set in machine state `state`?  NULL when it may, else why not. */
static const char *why_not_settable(const Sr800VariableInfo *info, unsigned state)
{
    const unsigned before_run = SR800_ST_INSTANTIATED | SR800_ST_INIT;
    switch (info->causality) {
    case SR800_INPUT:
        return state & (before_run | SR800_ST_STEP_COMPLETE | SR800_ST_EVENT | SR800_ST_CONTINUOUS)
                   ? NULL : "inputs can be set only before or between steps";
    case SR800_PARAMETER:
        if (info->variability == SR800_TUNABLE) {
            return state & (before_run | SR800_ST_STEP_COMPLETE | SR800_ST_EVENT)
                       ? NULL : "a tunable parameter can be set only before the run, "
                                "between steps or in event mode";
        }
        return state & before_run ? NULL
                                  : "a fixed parameter can be set only before initialisation ends";
    case SR800_OUTPUT:
        if (info->is_state) {
            return state & before_run ? NULL
                                      : "a state's start value can be set only before "
                                        "initialisation ends";
        }
        return "it is calculated";
    default:
        return "it is calculated";
    }
}

static fmi2Status check_value(const Sr800Instance *c, const Sr800VariableInfo *info, double x)
{
    if (!isfinite(x)) {
        sr800_log(c, fmi2Error, SR800_LOG_ERROR, "fmi2SetReal: %s = %g is not finite; rejected",
                  info->name, x);
        return fmi2Error;
    }
    if ((info->has_min && !(x >= info->min)) || (info->has_min_exclusive && !(x > info->min))) {
        sr800_log(c, fmi2Error, SR800_LOG_ERROR,
                  "fmi2SetReal: %s = %.17g is out of range: it must be %s %g; rejected",
                  info->name, x, info->has_min ? ">=" : ">", info->min);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    Sr800Instance *c = component;
    const unsigned allowed = SR800_ST_INSTANTIATED | SR800_ST_INIT | SR800_ST_STEP_COMPLETE |
                             SR800_ST_EVENT | SR800_ST_CONTINUOUS;
    if (sr800_check_state(c, "fmi2SetReal", allowed) != fmi2OK ||
        sr800_check_array(c, "fmi2SetReal", "vr", vr, nvr) != fmi2OK ||
        sr800_check_array(c, "fmi2SetReal", "value", value, nvr) != fmi2OK) {
        return fmi2Error;
    }
    /* check every value before any is applied, so a rejected call changes nothing */
    for (size_t i = 0; i < nvr; ++i) {
        if (check_vr(c, "fmi2SetReal", vr[i]) != fmi2OK) {
            return fmi2Error;
        }
        const Sr800VariableInfo *info = &sr800_variables[vr[i]];
        const char *why = why_not_settable(info, (unsigned)c->core.machine_state);
        if (why != NULL) {
            sr800_log(c, fmi2Error, SR800_LOG_ERROR,
                      "fmi2SetReal: %s (value reference %u) cannot be set in state %s: %s",
                      info->name, vr[i], sr800_state_name((unsigned)c->core.machine_state), why);
            return fmi2Error;
        }
        if (check_value(c, info, value[i]) != fmi2OK) {
            return fmi2Error;
        }
    }
    for (size_t i = 0; i < nvr; ++i) {
        c->core.v[vr[i]] = value[i];
        if (vr[i] >= SR800_VR_q1 && vr[i] <= SR800_VR_qd2) {
            c->core.hybrid.x[vr[i] - SR800_VR_q1] = value[i];
        }
    }
    return fmi2OK;
}

static fmi2Status no_such_variables(Sr800Instance *c, const char *function,
                                    const fmi2ValueReference vr[], size_t nvr, const void *value)
{
    if (sr800_check_state(c, function, SR800_ST_ANY) != fmi2OK ||
        sr800_check_array(c, function, "vr", vr, nvr) != fmi2OK ||
        sr800_check_array(c, function, "value", value, nvr) != fmi2OK) {
        return fmi2Error;
    }
    if (nvr > 0) {
        sr800_log(c, fmi2Error, SR800_LOG_ERROR,
                  "%s: unknown value reference %u (this FMU has only Real variables)", function,
                  vr[0]);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    return no_such_variables(c, "fmi2GetInteger", vr, nvr, value);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    return no_such_variables(c, "fmi2GetBoolean", vr, nvr, value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    return no_such_variables(c, "fmi2GetString", vr, nvr, value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    return no_such_variables(c, "fmi2SetInteger", vr, nvr, value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    return no_such_variables(c, "fmi2SetBoolean", vr, nvr, value);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    return no_such_variables(c, "fmi2SetString", vr, nvr, value);
}

/* Column of a known (state or input) in the Jacobian, or -1. */
static int known_column(fmi2ValueReference vr)
{
    if (vr >= SR800_VR_q1 && vr <= SR800_VR_qd2) {
        return (int)(vr - SR800_VR_q1);
    }
    if (vr == SR800_VR_tau1 || vr == SR800_VR_tau2) {
        return 4 + (int)(vr - SR800_VR_tau1);
    }
    return -1;
}

/* d(unknown)/d(known column j): derivatives from the model Jacobian, outputs by kinematics. */
static int partial(const Sr800Instance *c, double jac[4][6], fmi2ValueReference unknown,
                   int j, double *d)
{
    const double *v = c->core.v, *x = c->core.hybrid.x;
    if (unknown >= SR800_VR_der_q1 && unknown <= SR800_VR_der_qd2) {
        *d = jac[unknown - SR800_VR_der_q1][j];
        return 1;
    }
    if (unknown >= SR800_VR_q1 && unknown <= SR800_VR_qd2) {
        *d = (int)(unknown - SR800_VR_q1) == j ? 1.0 : 0.0;
        return 1;
    }
    if (unknown == SR800_VR_x || unknown == SR800_VR_y) {
        double dq[2][2];
        sr800_kinematic_jacobian(v, x, dq);
        *d = j < 2 ? dq[unknown == SR800_VR_y][j] : 0.0;
        return 1;
    }
    return 0;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component component,
                                        const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    Sr800Instance *c = component;
    const char *fn = "fmi2GetDirectionalDerivative";
    if (sr800_check_state(c, fn, VALUE_STATES & ~SR800_ST_ERROR) != fmi2OK ||
        sr800_check_array(c, fn, "vUnknown_ref", vUnknown_ref, nUnknown) != fmi2OK ||
        sr800_check_array(c, fn, "vKnown_ref", vKnown_ref, nKnown) != fmi2OK ||
        sr800_check_array(c, fn, "dvKnown", dvKnown, nKnown) != fmi2OK ||
        sr800_check_array(c, fn, "dvUnknown", dvUnknown, nUnknown) != fmi2OK) {
        return fmi2Error;
    }
    for (size_t k = 0; k < nKnown; ++k) {
        if (known_column(vKnown_ref[k]) < 0) {
            sr800_log(c, fmi2Error, SR800_LOG_ERROR,
                      "%s: value reference %u is not a state or an input", fn, vKnown_ref[k]);
            return fmi2Error;
        }
    }
    const Sr800Model m = sr800_model_at(c->core.v, &c->core.hybrid);
    const double tau[2] = {c->core.v[SR800_VR_tau1], c->core.v[SR800_VR_tau2]};
    double jac[4][6];
    const Sr800Result res = sr800_jacobian(&m, c->core.hybrid.mode, c->core.hybrid.x, tau, jac);
    if (res != SR800_OK) {
        sr800_log_failure(c, fmi2Discard, fn, res);
        return fmi2Discard;
    }
    for (size_t u = 0; u < nUnknown; ++u) {
        double sum = 0.0, d;
        for (size_t k = 0; k < nKnown; ++k) {
            if (!partial(c, jac, vUnknown_ref[u], known_column(vKnown_ref[k]), &d)) {
                sr800_log(c, fmi2Error, SR800_LOG_ERROR,
                          "%s: value reference %u is not a derivative or an output", fn,
                          vUnknown_ref[u]);
                return fmi2Error;
            }
            sum += d * dvKnown[k];
        }
        dvUnknown[u] = sum;
    }
    return fmi2OK;
}

/* Copy a core's bytes into *state, allocating the snapshot when *state is NULL. */
static fmi2Status store_snapshot(Sr800Instance *c, const char *fn, const void *bytes,
                                 fmi2FMUstate *state)
{
    if (*state == NULL) {
        *state = c->allocate(1, sizeof(Sr800Core));
        if (*state == NULL) {
            sr800_log(c, fmi2Error, SR800_LOG_ERROR, "%s: out of memory", fn);
            return fmi2Error;
        }
    }
    memcpy(*state, bytes, sizeof(Sr800Core));
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component component, fmi2FMUstate *state)
{
    Sr800Instance *c = component;
    if (sr800_check_state(c, "fmi2GetFMUstate", SNAPSHOT_STATES) != fmi2OK ||
        sr800_check_array(c, "fmi2GetFMUstate", "FMUstate", state, 1) != fmi2OK) {
        return fmi2Error;
    }
    return store_snapshot(c, "fmi2GetFMUstate", &c->core, state);
}

/* Is `bytes` a snapshot of this FMU's layout?  Logs why not. */
static fmi2Status check_snapshot(const Sr800Instance *c, const char *fn, const void *bytes,
                                 size_t size)
{
    Sr800Core header;
    if (size != sizeof header) {
        sr800_log(c, fmi2Error, SR800_LOG_ERROR,
                  "%s: the state has %zu bytes, this FMU's state has %zu", fn, size,
                  sizeof header);
        return fmi2Error;
    }
    memcpy(&header, bytes, sizeof header);
    if (header.magic != SR800_STATE_MAGIC || header.version != SR800_STATE_VERSION ||
        header.size != sizeof header || header.num_variables != SR800_NUM_VARIABLES) {
        sr800_log(c, fmi2Error, SR800_LOG_ERROR,
                  "%s: not a state of this FMU (magic 0x%08x, version %u, size %llu; "
                  "expected 0x%08x, version %u, size %zu)", fn, header.magic, header.version,
                  (unsigned long long)header.size, SR800_STATE_MAGIC, SR800_STATE_VERSION,
                  sizeof header);
        return fmi2Error;
    }
    const unsigned st = (unsigned)header.machine_state;
    const int modes_ok = header.hybrid.mode[0] >= -1 && header.hybrid.mode[0] <= 1 &&
                         header.hybrid.mode[1] >= -1 && header.hybrid.mode[1] <= 1;
    if (st == 0 || (st & (st - 1)) != 0 || st > SR800_ST_ERROR || !modes_ok) {
        sr800_log(c, fmi2Error, SR800_LOG_ERROR,
                  "%s: the state is damaged (machine state %u, friction modes %d, %d)", fn, st,
                  header.hybrid.mode[0], header.hybrid.mode[1]);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component component, fmi2FMUstate state)
{
    Sr800Instance *c = component;
    if (sr800_check_state(c, "fmi2SetFMUstate", SNAPSHOT_STATES) != fmi2OK ||
        sr800_check_array(c, "fmi2SetFMUstate", "FMUstate", state, 1) != fmi2OK ||
        check_snapshot(c, "fmi2SetFMUstate", state, sizeof(Sr800Core)) != fmi2OK) {
        return fmi2Error;
    }
    memcpy(&c->core, state, sizeof(Sr800Core));
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component component, fmi2FMUstate *state)
{
    Sr800Instance *c = component;
    if (sr800_check_state(c, "fmi2FreeFMUstate", SR800_ST_ANY) != fmi2OK ||
        sr800_check_array(c, "fmi2FreeFMUstate", "FMUstate", state, 1) != fmi2OK) {
        return fmi2Error;
    }
    c->release(*state);
    *state = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component component, fmi2FMUstate state, size_t *size)
{
    Sr800Instance *c = component;
    if (sr800_check_state(c, "fmi2SerializedFMUstateSize", SR800_ST_ANY) != fmi2OK ||
        sr800_check_array(c, "fmi2SerializedFMUstateSize", "FMUstate", state, 1) != fmi2OK ||
        sr800_check_array(c, "fmi2SerializedFMUstateSize", "size", size, 1) != fmi2OK) {
        return fmi2Error;
    }
    *size = sizeof(Sr800Core);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component component, fmi2FMUstate state,
                                 fmi2Byte serializedState[], size_t size)
{
    Sr800Instance *c = component;
    const char *fn = "fmi2SerializeFMUstate";
    if (sr800_check_state(c, fn, SR800_ST_ANY) != fmi2OK ||
        sr800_check_array(c, fn, "FMUstate", state, 1) != fmi2OK ||
        sr800_check_array(c, fn, "serializedState", serializedState, 1) != fmi2OK) {
        return fmi2Error;
    }
    if (size < sizeof(Sr800Core)) {
        sr800_log(c, fmi2Error, SR800_LOG_ERROR, "%s: buffer of %zu bytes, %zu needed", fn,
                  size, sizeof(Sr800Core));
        return fmi2Error;
    }
    memcpy(serializedState, state, sizeof(Sr800Core));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component component, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *state)
{
    Sr800Instance *c = component;
    const char *fn = "fmi2DeSerializeFMUstate";
    if (sr800_check_state(c, fn, SR800_ST_ANY) != fmi2OK ||
        sr800_check_array(c, fn, "serializedState", serializedState, 1) != fmi2OK ||
        sr800_check_array(c, fn, "FMUstate", state, 1) != fmi2OK ||
        check_snapshot(c, fn, serializedState, size) != fmi2OK) {
        return fmi2Error;
    }
    return store_snapshot(c, fn, serializedState, state);
}
