/* Get/set of variables, directional derivatives and FMU state snapshots, for any FMI version. */
#include <math.h>
#include <string.h>

#include "sr800_instance.h"

#define SET_STATES (SR800_ST_INSTANTIATED | SR800_ST_INIT | SR800_ST_STEP_COMPLETE | \
                    SR800_ST_EVENT | SR800_ST_CONTINUOUS)
/* the machine states a snapshot of each interface can hold */
#define CS_STATES (SR800_ST_INSTANTIATED | SR800_ST_INIT | SR800_ST_STEP_COMPLETE | \
                   SR800_ST_STEP_FAILED | SR800_ST_TERMINATED | SR800_ST_ERROR)
#define ME_STATES (SR800_ST_INSTANTIATED | SR800_ST_INIT | SR800_ST_EVENT | \
                   SR800_ST_CONTINUOUS | SR800_ST_TERMINATED | SR800_ST_ERROR)

static Sr800Status check_vr(const Sr800Instance *c, const char *fn, unsigned vr)
{
    if (vr >= SR800_NUM_VARIABLES) {
        sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR, "%s: unknown value reference %u", fn,
                  vr);
        return SR800_STATUS_ERROR;
    }
    return SR800_STATUS_OK;
}

static int is_state_vr(unsigned vr)
{
    return vr >= SR800_VR_q1 && vr <= SR800_VR_qd2;
}

/* The value of any real variable now (outputs and derivatives are computed). */
static Sr800Status get_value(Sr800Instance *c, const char *fn, unsigned vr, double *value)
{
    const Sr800HybridState *s = &c->core.hybrid;
    if (is_state_vr(vr)) {
        *value = s->x[vr - SR800_VR_q1];
        return SR800_STATUS_OK;
    }
    if (vr == SR800_VR_x || vr == SR800_VR_y) {
        double x, y;
        sr800_forward_kinematics(c->core.v, s->x, &x, &y);
        *value = vr == SR800_VR_x ? x : y;
        return SR800_STATUS_OK;
    }
    if (vr >= SR800_VR_der_q1 && vr <= SR800_VR_der_qd2) {
        const Sr800Model m = sr800_model_at(c->core.v, s);
        const double tau[2] = {c->core.v[SR800_VR_tau1], c->core.v[SR800_VR_tau2]};
        double dx[4];
        const Sr800Result res = sr800_derivatives(&m, s->mode, s->x, tau, dx);
        if (res != SR800_OK) {
            sr800_log_failure(c, SR800_STATUS_DISCARD, fn, res);
            return SR800_STATUS_DISCARD;
        }
        *value = dx[vr - SR800_VR_der_q1];
        return SR800_STATUS_OK;
    }
    *value = c->core.v[vr];
    return SR800_STATUS_OK;
}

Sr800Status sr800_get_reals(Sr800Instance *c, const char *fn, const unsigned vr[], size_t n,
                            double value[])
{
    if (sr800_check_state(c, fn, SR800_ST_GETTERS) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "vr", vr, n) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "value", value, n) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    Sr800Status status = SR800_STATUS_OK;
    for (size_t i = 0; i < n; ++i) {
        if (check_vr(c, fn, vr[i]) != SR800_STATUS_OK) {
            return SR800_STATUS_ERROR;
        }
        const Sr800Status s = get_value(c, fn, vr[i], &value[i]);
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

/* Is x a valid value of `info`?  Else one log line and `refusal` (the caller's status). */
static Sr800Status check_value(const Sr800Instance *c, const char *fn,
                               const Sr800VariableInfo *info, double x, Sr800Status refusal)
{
    const int finite = isfinite(x);
    if (finite && !(info->has_min && !(x >= info->min)) &&
        !(info->has_min_exclusive && !(x > info->min))) {
        return SR800_STATUS_OK; /* the per-step path: nothing formatted */
    }
    const unsigned category = refusal == SR800_STATUS_DISCARD ? SR800_LOG_DISCARD
                                                              : SR800_LOG_ERROR;
    char text[32];
    sr800_format_real(text, x);
    if (!finite) {
        sr800_log(c, refusal, category, "%s: %s = %s is not finite; rejected", fn, info->name,
                  text);
    } else {
        sr800_log(c, refusal, category, "%s: %s = %s is out of range: it must be %s %g; rejected",
                  fn, info->name, text, info->has_min ? ">=" : ">", info->min);
    }
    return refusal;
}

Sr800Status sr800_set_reals(Sr800Instance *c, const char *fn, const unsigned vr[], size_t n,
                            const double value[])
{
    if (sr800_check_state(c, fn, SET_STATES) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "vr", vr, n) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "value", value, n) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    /* check every value before any is applied, so a rejected call changes nothing */
    for (size_t i = 0; i < n; ++i) {
        if (check_vr(c, fn, vr[i]) != SR800_STATUS_OK) {
            return SR800_STATUS_ERROR;
        }
        const Sr800VariableInfo *info = &sr800_variables[vr[i]];
        const char *why = why_not_settable(info, (unsigned)c->core.machine_state);
        if (why != NULL) {
            sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR,
                      "%s: %s (value reference %u) cannot be set in state %s: %s", fn,
                      info->name, vr[i], sr800_state_name((unsigned)c->core.machine_state), why);
            return SR800_STATUS_ERROR;
        }
        /* FMI 2.0 allows fmi2Discard here: the value is refused, the call does nothing and
         * the instance goes on (fmi2Error would end it) */
        const Sr800Status valid = check_value(c, fn, info, value[i], SR800_STATUS_DISCARD);
        if (valid != SR800_STATUS_OK) {
            return valid;
        }
    }
    for (size_t i = 0; i < n; ++i) {
        c->core.v[vr[i]] = value[i];
        if (is_state_vr(vr[i])) {
            c->core.hybrid.x[vr[i] - SR800_VR_q1] = value[i];
        }
    }
    return SR800_STATUS_OK;
}

Sr800Status sr800_no_such_variables(Sr800Instance *c, const char *fn, int setter,
                                    const unsigned vr[], size_t n, const void *value)
{
    if (sr800_check_state(c, fn, setter ? SET_STATES : SR800_ST_GETTERS) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "vr", vr, n) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "value", value, n) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    if (n > 0) {
        sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR,
                  "%s: unknown value reference %u (this FMU has only Real variables)", fn, vr[0]);
        return SR800_STATUS_ERROR;
    }
    return SR800_STATUS_OK;
}

/* Column of a known (state or input) in the Jacobian, or -1. */
static int known_column(unsigned vr)
{
    if (is_state_vr(vr)) {
        return (int)(vr - SR800_VR_q1);
    }
    if (vr == SR800_VR_tau1 || vr == SR800_VR_tau2) {
        return 4 + (int)(vr - SR800_VR_tau1);
    }
    return -1;
}

/* d(unknown)/d(known column j): derivatives from the model Jacobian, outputs by kinematics. */
static int partial(const Sr800Instance *c, double jac[4][6], unsigned unknown, int j, double *d)
{
    const double *v = c->core.v, *x = c->core.hybrid.x;
    if (unknown >= SR800_VR_der_q1 && unknown <= SR800_VR_der_qd2) {
        *d = jac[unknown - SR800_VR_der_q1][j];
        return 1;
    }
    if (is_state_vr(unknown)) {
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

Sr800Status sr800_directional_derivative(Sr800Instance *c, const char *fn,
                                         const unsigned unknown[], size_t n_unknown,
                                         const unsigned known[], size_t n_known,
                                         const double seed[], double sensitivity[])
{
    if (sr800_check_state(c, fn, SR800_ST_GETTERS) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "vUnknown_ref", unknown, n_unknown) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "vKnown_ref", known, n_known) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "dvKnown", seed, n_known) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "dvUnknown", sensitivity, n_unknown) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    for (size_t k = 0; k < n_known; ++k) {
        if (known_column(known[k]) < 0) {
            sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR,
                      "%s: value reference %u is not a state or an input", fn, known[k]);
            return SR800_STATUS_ERROR;
        }
    }
    const Sr800Model m = sr800_model_at(c->core.v, &c->core.hybrid);
    const double tau[2] = {c->core.v[SR800_VR_tau1], c->core.v[SR800_VR_tau2]};
    double jac[4][6];
    const Sr800Result res = sr800_jacobian(&m, c->core.hybrid.mode, c->core.hybrid.x, tau, jac);
    if (res != SR800_OK) {
        /* FMI 2.0 allows no fmi2Discard from this function */
        sr800_log_failure(c, SR800_STATUS_ERROR, fn, res);
        return SR800_STATUS_ERROR;
    }
    for (size_t u = 0; u < n_unknown; ++u) {
        double sum = 0.0, d;
        for (size_t k = 0; k < n_known; ++k) {
            if (!partial(c, jac, unknown[u], known_column(known[k]), &d)) {
                sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR,
                          "%s: value reference %u is not a derivative or an output", fn,
                          unknown[u]);
                return SR800_STATUS_ERROR;
            }
            sum += d * seed[k];
        }
        sensitivity[u] = sum;
    }
    return SR800_STATUS_OK;
}

/* Copy a core's bytes into *snapshot, allocating the snapshot when *snapshot is NULL. */
static Sr800Status store_snapshot(Sr800Instance *c, const char *fn, const void *bytes,
                                  void **snapshot)
{
    if (*snapshot == NULL) {
        *snapshot = c->allocate(1, sizeof(Sr800Core));
        if (*snapshot == NULL) {
            sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR, "%s: out of memory", fn);
            return SR800_STATUS_ERROR;
        }
    }
    memcpy(*snapshot, bytes, sizeof(Sr800Core));
    return SR800_STATUS_OK;
}

Sr800Status sr800_get_snapshot(Sr800Instance *c, const char *fn, void **snapshot)
{
    if (sr800_check_state(c, fn, SR800_ST_ANY) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "FMUstate", snapshot, 1) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    return store_snapshot(c, fn, &c->core, snapshot);
}

/* Every value a snapshot carries, checked as fmi2SetReal would check it: a restored
 * state must not bring in what setting the variables could not. */
static Sr800Status check_snapshot_values(const Sr800Instance *c, const char *fn,
                                         const Sr800Core *core)
{
    for (unsigned vr = 0; vr < SR800_NUM_VARIABLES; ++vr) {
        const Sr800VariableInfo *info = &sr800_variables[vr];
        const int settable = info->causality == SR800_INPUT ||
                             info->causality == SR800_PARAMETER || info->is_state;
        if (settable &&
            check_value(c, fn, info, core->v[vr], SR800_STATUS_ERROR) != SR800_STATUS_OK) {
            return SR800_STATUS_ERROR;
        }
    }
    for (int i = 0; i < 4; ++i) {
        if (check_value(c, fn, &sr800_variables[SR800_VR_q1 + i], core->hybrid.x[i],
                        SR800_STATUS_ERROR) != SR800_STATUS_OK) {
            return SR800_STATUS_ERROR;
        }
    }
    if (!isfinite(core->hybrid.time) || !isfinite(core->last_successful_time)) {
        sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR,
                  "%s: the state's time %g (last successful %g) is not finite", fn,
                  core->hybrid.time, core->last_successful_time);
        return SR800_STATUS_ERROR;
    }
    return SR800_STATUS_OK;
}

/* Is `bytes` a snapshot of this FMU's layout?  Logs why not. */
static Sr800Status check_snapshot(const Sr800Instance *c, const char *fn, const void *bytes,
                                  size_t size)
{
    Sr800Core header;
    if (size != sizeof header) {
        sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR,
                  "%s: the state has %zu bytes, this FMU's state has %zu", fn, size,
                  sizeof header);
        return SR800_STATUS_ERROR;
    }
    memcpy(&header, bytes, sizeof header);
    if (header.magic != SR800_STATE_MAGIC || header.version != SR800_STATE_VERSION ||
        header.size != sizeof header || header.num_variables != SR800_NUM_VARIABLES) {
        sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR,
                  "%s: not a state of this FMU (magic 0x%08x, version %u, size %llu; "
                  "expected 0x%08x, version %u, size %zu)", fn, header.magic, header.version,
                  (unsigned long long)header.size, SR800_STATE_MAGIC, SR800_STATE_VERSION,
                  sizeof header);
        return SR800_STATUS_ERROR;
    }
    if (header.interface != (int32_t)c->interface) {
        sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR,
                  "%s: a %s state cannot be restored into a %s instance", fn,
                  header.interface == SR800_MODEL_EXCHANGE ? "model-exchange" : "co-simulation",
                  c->interface == SR800_MODEL_EXCHANGE ? "model-exchange" : "co-simulation");
        return SR800_STATUS_ERROR;
    }
    const unsigned st = (unsigned)header.machine_state;
    const unsigned possible = c->interface == SR800_CO_SIMULATION ? CS_STATES : ME_STATES;
    const int modes_ok = header.hybrid.mode[0] >= -1 && header.hybrid.mode[0] <= 1 &&
                         header.hybrid.mode[1] >= -1 && header.hybrid.mode[1] <= 1;
    if (st == 0 || (st & (st - 1)) != 0 || !(st & possible) || !modes_ok) {
        sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR,
                  "%s: the state is damaged (machine state %u, friction modes %d, %d)", fn, st,
                  header.hybrid.mode[0], header.hybrid.mode[1]);
        return SR800_STATUS_ERROR;
    }
    return check_snapshot_values(c, fn, &header);
}

Sr800Status sr800_set_snapshot(Sr800Instance *c, const char *fn, const void *snapshot)
{
    if (sr800_check_state(c, fn, SR800_ST_ANY) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "FMUstate", snapshot, 1) != SR800_STATUS_OK ||
        check_snapshot(c, fn, snapshot, sizeof(Sr800Core)) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    memcpy(&c->core, snapshot, sizeof(Sr800Core));
    return SR800_STATUS_OK;
}

Sr800Status sr800_free_snapshot(Sr800Instance *c, const char *fn, void **snapshot)
{
    if (sr800_check_state(c, fn, SR800_ST_ANY) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "FMUstate", snapshot, 1) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    c->release(*snapshot);
    *snapshot = NULL;
    return SR800_STATUS_OK;
}

Sr800Status sr800_serialized_size(Sr800Instance *c, const char *fn, const void *snapshot,
                                  size_t *size)
{
    if (sr800_check_state(c, fn, SR800_ST_ANY) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "FMUstate", snapshot, 1) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "size", size, 1) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    *size = sizeof(Sr800Core);
    return SR800_STATUS_OK;
}

Sr800Status sr800_serialize(Sr800Instance *c, const char *fn, const void *snapshot,
                            char bytes[], size_t size)
{
    if (sr800_check_state(c, fn, SR800_ST_ANY) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "FMUstate", snapshot, 1) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "serializedState", bytes, 1) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    if (size < sizeof(Sr800Core)) {
        sr800_log(c, SR800_STATUS_ERROR, SR800_LOG_ERROR, "%s: buffer of %zu bytes, %zu needed",
                  fn, size, sizeof(Sr800Core));
        return SR800_STATUS_ERROR;
    }
    memcpy(bytes, snapshot, sizeof(Sr800Core));
    return SR800_STATUS_OK;
}

Sr800Status sr800_deserialize(Sr800Instance *c, const char *fn, const char bytes[],
                              size_t size, void **snapshot)
{
    if (sr800_check_state(c, fn, SR800_ST_ANY) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "serializedState", bytes, 1) != SR800_STATUS_OK ||
        sr800_check_array(c, fn, "FMUstate", snapshot, 1) != SR800_STATUS_OK ||
        check_snapshot(c, fn, bytes, size) != SR800_STATUS_OK) {
        return SR800_STATUS_ERROR;
    }
    return store_snapshot(c, fn, bytes, snapshot);
}
