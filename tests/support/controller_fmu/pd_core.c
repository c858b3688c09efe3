/* The PD controller FMU's version-neutral core: start values, the law, get/set, doStep, FMU states. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pd_core.h"

/* The start values, as tests/support/controller_fmus.py's VARIABLES declare them;
 * PD_DEGREES: gains per degree (tests/support/foreign_controller_fmus.py), the same law
 * once the inputs are in degrees. */
#ifdef PD_DEGREES
#define PD_GAIN(g) ((g) / 57.29577951308232)
#else
#define PD_GAIN(g) (g)
#endif
static const double START[PD_NVR] = {
    [PD_KP1] = PD_GAIN(40.0), [PD_KP2] = PD_GAIN(40.0),
    [PD_KV1] = PD_GAIN(10.0), [PD_KV2] = PD_GAIN(10.0),
    [PD_FAIL_AT] = 1e300, [PD_NAN_AT] = 1e300,
    [PD_MODE] = 0.0, [PD_USE_KV] = 1.0, [PD_LAW] = PD_LAW_PD,
};

void pd_setup(PdInstance *instance, char *name, PdEmit emit)
{
    instance->name = name;
    instance->emit = emit;
    pd_reset(instance);
}

void pd_reset(PdInstance *instance)
{
    memcpy(instance->state.values, START, sizeof START);
    instance->state.held[0] = 0.0;
    instance->state.held[1] = 0.0;
    instance->state.mode = PD_INSTANTIATED;
}

void pd_log(const PdInstance *instance, int error, const char *format, ...)
{
    char message[512];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    instance->emit(instance, error, message);
}

/* The law, with the products and the sum in the order of the Python PD (bit for bit). */
static void pd_law(const double *v, double tau[2])
{
    const double q1 = v[PD_Q1], q2 = v[PD_Q2], qd1 = v[PD_QD1], qd2 = v[PD_QD2];
    const double q1d = v[PD_Q1D], q2d = v[PD_Q2D];
    const double q1d_dot = v[PD_Q1D_DOT], q2d_dot = v[PD_Q2D_DOT];
    const double kp1 = v[PD_KP1], kp2 = v[PD_KP2], kv1 = v[PD_KV1], kv2 = v[PD_KV2];
    const int velocity = v[PD_MODE] == 0.0 && v[PD_USE_KV] != 0.0 && v[PD_LAW] == PD_LAW_PD;
    const double tau1 = velocity ? kv1 * (q1d_dot - qd1) + kp1 * (q1d - q1) : kp1 * (q1d - q1);
    const double tau2 = velocity ? kv2 * (q2d_dot - qd2) + kp2 * (q2d - q2) : kp2 * (q2d - q2);
#ifdef PD_NEGATED /* the other sign convention: it outputs the torques' negatives */
    tau[0] = -tau1;
    tau[1] = -tau2;
#else
    tau[0] = tau1;
    tau[1] = tau2;
#endif
}

/* The torques the importer reads now: NaN from time nan_at on. */
static void pd_outputs(const PdState *s, double tau[2])
{
#ifdef PD_DELAYED
    tau[0] = s->held[0];
    tau[1] = s->held[1];
#else
    pd_law(s->values, tau);
#endif
    if (s->values[PD_TIME] >= s->values[PD_NAN_AT]) {
        tau[0] = NAN;
        tau[1] = NAN;
    }
}

static int settable(unsigned vr)
{
    return (vr >= PD_Q1 && vr <= PD_Q2D_DOT) || (vr >= PD_KP1 && vr <= PD_NAN_AT);
}

PdStatus pd_set(PdInstance *instance, const char *fn, const unsigned vr[], size_t n,
                const double values[])
{
    if (instance->state.mode == PD_TERMINATED) {
        pd_log(instance, 1, "%s: the instance is terminated", fn);
        return PD_ERROR;
    }
    for (size_t i = 0; i < n; ++i) {
        if (!settable(vr[i])) {
            pd_log(instance, 1, "%s: value reference %u is not an input or a parameter", fn,
                   vr[i]);
            return PD_ERROR;
        }
    }
    for (size_t i = 0; i < n; ++i) {
        instance->state.values[vr[i]] = values[i];
    }
    return PD_OK;
}

PdStatus pd_get(const PdInstance *instance, const char *fn, const unsigned vr[], size_t n,
                double values[])
{
    double tau[2];
    pd_outputs(&instance->state, tau);
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] >= PD_MODE) {
            pd_log(instance, 1, "%s: no real variable has value reference %u", fn, vr[i]);
            return PD_ERROR;
        }
        const double *v = instance->state.values;
        values[i] = vr[i] == PD_TAU1   ? tau[0]
                    : vr[i] == PD_TAU2 ? tau[1]
                    : vr[i] == PD_E1   ? v[PD_Q1D] - v[PD_Q1]
                    : vr[i] == PD_ED1  ? v[PD_Q1D_DOT] - v[PD_QD1]
                                       : v[vr[i]];
    }
    return PD_OK;
}

static const char *const SWITCH_NAMES[] = {"mode", "use_kv", "law"};

PdStatus pd_check_switch(const PdInstance *instance, const char *fn, unsigned accepted,
                         unsigned vr, long long value)
{
    if (instance->state.mode == PD_TERMINATED) {
        pd_log(instance, 1, "%s: the instance is terminated", fn);
        return PD_ERROR;
    }
    if (vr < PD_MODE || vr >= PD_NVR || !(accepted & PD_SWITCH(vr))) {
        pd_log(instance, 1, "%s: value reference %u is not a parameter of this type", fn, vr);
        return PD_ERROR;
    }
    const long long low = vr == PD_LAW ? PD_LAW_PD : 0;
    if (value < low || value > low + 1) {
        pd_log(instance, 1, "%s: %s = %lld is not %lld or %lld", fn, SWITCH_NAMES[vr - PD_MODE],
               value, low, low + 1);
        return PD_ERROR;
    }
    return PD_OK;
}

void pd_put_switch(PdInstance *instance, unsigned vr, long long value)
{
    instance->state.values[vr] = (double)value;
}

PdStatus pd_get_switch(const PdInstance *instance, const char *fn, unsigned accepted,
                       unsigned vr, long long *value)
{
    if (vr < PD_MODE || vr >= PD_NVR || !(accepted & PD_SWITCH(vr))) {
        pd_log(instance, 1, "%s: value reference %u is not a parameter of this type", fn, vr);
        return PD_ERROR;
    }
    *value = (long long)instance->state.values[vr];
    return PD_OK;
}

static PdStatus in_mode(const PdInstance *instance, const char *fn, PdMode mode)
{
    if (instance->state.mode != mode) {
        pd_log(instance, 1, "%s: not allowed in this state of the instance", fn);
        return PD_ERROR;
    }
    return PD_OK;
}

PdStatus pd_enter_initialization(PdInstance *instance, const char *fn, double start_time)
{
    if (in_mode(instance, fn, PD_INSTANTIATED) != PD_OK) {
        return PD_ERROR;
    }
    instance->state.values[PD_TIME] = start_time;
    instance->state.mode = PD_INITIALIZATION;
    return PD_OK;
}

PdStatus pd_exit_initialization(PdInstance *instance, const char *fn)
{
    if (in_mode(instance, fn, PD_INITIALIZATION) != PD_OK) {
        return PD_ERROR;
    }
    instance->state.mode = PD_STEPPING;
    return PD_OK;
}

PdStatus pd_do_step(PdInstance *instance, const char *fn, double t, double h)
{
    PdState *s = &instance->state;
    if (in_mode(instance, fn, PD_STEPPING) != PD_OK) {
        return PD_ERROR;
    }
    if (!(h > 0.0)) {
        pd_log(instance, 1, "%s: communicationStepSize %.17g is not positive", fn, h);
        return PD_ERROR;
    }
    if (t >= s->values[PD_FAIL_AT]) {
        pd_log(instance, 1, "doStep failed at t=%.17g (fail_at=%.17g)", t, s->values[PD_FAIL_AT]);
        return PD_ERROR;
    }
#ifdef PD_DELAYED
    pd_law(s->values, s->held);
#endif
    s->values[PD_TIME] = t + h;
    return PD_OK;
}

PdStatus pd_terminate(PdInstance *instance, const char *fn)
{
    if (instance->state.mode != PD_STEPPING && instance->state.mode != PD_INITIALIZATION) {
        return in_mode(instance, fn, PD_STEPPING);
    }
    instance->state.mode = PD_TERMINATED;
    return PD_OK;
}

#ifndef PD_DELAYED
/* d tau_i / d value_vr of the law: kp and kv of the joint, minus for the measurement. */
static double pd_partial(const double *v, unsigned tau, unsigned vr)
{
    const int joint = tau == PD_TAU1 ? 0 : 1;
    const unsigned q = joint ? PD_Q2 : PD_Q1, qd = joint ? PD_QD2 : PD_QD1;
    const unsigned qr = joint ? PD_Q2D : PD_Q1D, qdr = joint ? PD_Q2D_DOT : PD_Q1D_DOT;
    const double kp = v[joint ? PD_KP2 : PD_KP1], kv = v[joint ? PD_KV2 : PD_KV1];
    return vr == q ? -kp : vr == qr ? kp : vr == qd ? -kv : vr == qdr ? kv : 0.0;
}
#endif

PdStatus pd_directional(const PdInstance *instance, const char *fn, const unsigned unknown[],
                        size_t n_unknown, const unsigned known[], size_t n_known,
                        const double seed[], double out[])
{
#ifdef PD_DELAYED
    (void)unknown;
    (void)n_unknown;
    (void)known;
    (void)n_known;
    (void)seed;
    (void)out;
    return pd_refuse(instance, fn);
#else
    for (size_t i = 0; i < n_unknown; ++i) {
        if (unknown[i] != PD_TAU1 && unknown[i] != PD_TAU2) {
            pd_log(instance, 1, "%s: unknown %u is not an output", fn, unknown[i]);
            return PD_ERROR;
        }
        out[i] = 0.0;
        for (size_t j = 0; j < n_known; ++j) {
            if (known[j] < PD_Q1 || known[j] > PD_Q2D_DOT) {
                pd_log(instance, 1, "%s: known %u is not an input", fn, known[j]);
                return PD_ERROR;
            }
            out[i] += pd_partial(instance->state.values, unknown[i], known[j]) * seed[j];
        }
    }
    return PD_OK;
#endif
}

PdStatus pd_refuse(const PdInstance *instance, const char *fn)
{
    pd_log(instance, 1, "%s: not supported by this FMU", fn);
    return PD_ERROR;
}

#ifdef PD_NOSTATE
PdStatus pd_get_state(const PdInstance *instance, const char *fn, void **state)
{
    (void)state;
    return pd_refuse(instance, fn);
}

PdStatus pd_set_state(PdInstance *instance, const char *fn, const void *state)
{
    (void)state;
    return pd_refuse(instance, fn);
}

PdStatus pd_free_state(const PdInstance *instance, const char *fn, void **state)
{
    (void)state;
    return pd_refuse(instance, fn);
}
#else
PdStatus pd_get_state(const PdInstance *instance, const char *fn, void **state)
{
    PdState *copy = *state != NULL ? *state : malloc(sizeof *copy);
    if (copy == NULL) {
        pd_log(instance, 1, "%s: out of memory", fn);
        return PD_ERROR;
    }
    *copy = instance->state;
    *state = copy;
    return PD_OK;
}

PdStatus pd_set_state(PdInstance *instance, const char *fn, const void *state)
{
    if (state == NULL) {
        pd_log(instance, 1, "%s: the FMU state is NULL", fn);
        return PD_ERROR;
    }
    instance->state = *(const PdState *)state;
    return PD_OK;
}

PdStatus pd_free_state(const PdInstance *instance, const char *fn, void **state)
{
    (void)instance;
    (void)fn;
    if (state != NULL) {
        free(*state);
        *state = NULL;
    }
    return PD_OK;
}
#endif
