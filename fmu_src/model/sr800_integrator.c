/* Hybrid fixed-step RK4 for the SR-800: stick/slip switches located inside the step. */
#include "sr800_integrator.h"

#include <math.h>
#include <stddef.h>

/* Consecutive switches at one instant before the point is declared a Zeno point. */
#define MAX_SWITCHES_AT_ONE_TIME 16
#define MAX_ROOT_ITERATIONS 200

Sr800Model sr800_model_at(const double *v, const Sr800HybridState *s)
{
    Sr800Model m;
    m.v = v;
    m.fp = s->perturbed ? v[SR800_VR_FP] : 1.0;
    m.smooth = v[SR800_VR_friction_eps] > 0.0;
    return m;
}

static void report(const Sr800EventSink *sink, double t, int joint, int from, int to)
{
    if (sink != NULL && sink->hook != NULL && from != to) {
        sink->hook(sink->context, t, joint, from, to);
    }
}

static Sr800Result decide_and_report(const Sr800Model *m, Sr800HybridState *s,
                                     const double tau[2], const int decide[2],
                                     const Sr800EventSink *sink)
{
    const int before[2] = {s->mode[0], s->mode[1]};
    const Sr800Result res = sr800_decide_modes(m, decide, s->x, tau, s->mode);
    if (res == SR800_OK) {
        for (int i = 0; i < 2; ++i) {
            report(sink, s->time, i, before[i], s->mode[i]);
        }
    }
    return res;
}

/* Give the joints at rest their modes, together.  The sliding joints marked in `stopped`
 * have come to rest: their velocity is set to exactly 0.  Then every joint at rest (those
 * and the stuck ones) is decided in one decision, after which no switching function is
 * negative; the rounds after the first are a guard for a plant whose M is not positive
 * definite, which is reported instead (SR800_NOT_POSITIVE_DEFINITE). */
static Sr800Result settle_modes(const Sr800Model *m, Sr800HybridState *s, const double tau[2],
                                const int stopped[2], const Sr800EventSink *sink)
{
    int stop[2] = {stopped[0], stopped[1]};
    for (int round = 0; round < MAX_SWITCHES_AT_ONE_TIME; ++round) {
        int at_rest[2];
        for (int i = 0; i < 2; ++i) {
            if (stop[i] && s->mode[i] != SR800_STUCK) {
                s->x[2 + i] = 0.0; /* the velocity reached zero: make it exact */
            }
            at_rest[i] = s->x[2 + i] == 0.0;
        }
        Sr800Result res = decide_and_report(m, s, tau, at_rest, sink);
        if (res != SR800_OK) {
            return res;
        }
        double g[2];
        res = sr800_indicators(m, s->mode, s->x, tau, g);
        if (res != SR800_OK) {
            return res;
        }
        stop[0] = g[0] < 0.0;
        stop[1] = g[1] < 0.0;
        if (!stop[0] && !stop[1]) {
            return SR800_OK;
        }
    }
    return SR800_EVENT_LIMIT;
}

/* A joint that moves slides the way it moves, whatever mode it had. */
static void slide_if_moving(Sr800HybridState *s, int i, const Sr800EventSink *sink)
{
    const double qd = s->x[2 + i];
    if (qd != 0.0) {
        const int sliding = qd > 0.0 ? SR800_SLIDE_POS : SR800_SLIDE_NEG;
        report(sink, s->time, i, s->mode[i], sliding);
        s->mode[i] = sliding;
    }
}

Sr800Result sr800_refresh_modes(const double *v, Sr800HybridState *s, const double tau[2],
                                const Sr800EventSink *sink)
{
    s->perturbed = s->time >= v[SR800_VR_t_perturb];
    const Sr800Model m = sr800_model_at(v, s);
    if (m.smooth) {
        double M[3];
        return sr800_inertia(&m, s->x[1], M);
    }
    slide_if_moving(s, 0, sink);
    slide_if_moving(s, 1, sink);
    const int none_stopped[2] = {0, 0};
    return settle_modes(&m, s, tau, none_stopped, sink);
}

static int all_finite(const double x[4])
{
    return isfinite(x[0]) && isfinite(x[1]) && isfinite(x[2]) && isfinite(x[3]);
}

/* One classical RK4 step of size h in fixed modes. */
static Sr800Result rk4(const Sr800Model *m, const int mode[2], const double x[4],
                       const double tau[2], double h, double out[4])
{
    double k1[4], k2[4], k3[4], k4[4], xs[4];
    Sr800Result res = sr800_derivatives(m, mode, x, tau, k1);
    for (int i = 0; i < 4 && res == SR800_OK; ++i) {
        xs[i] = x[i] + 0.5 * h * k1[i];
    }
    if (res == SR800_OK) {
        res = sr800_derivatives(m, mode, xs, tau, k2);
    }
    for (int i = 0; i < 4 && res == SR800_OK; ++i) {
        xs[i] = x[i] + 0.5 * h * k2[i];
    }
    if (res == SR800_OK) {
        res = sr800_derivatives(m, mode, xs, tau, k3);
    }
    for (int i = 0; i < 4 && res == SR800_OK; ++i) {
        xs[i] = x[i] + h * k3[i];
    }
    if (res == SR800_OK) {
        res = sr800_derivatives(m, mode, xs, tau, k4);
    }
    if (res != SR800_OK) {
        return res;
    }
    for (int i = 0; i < 4; ++i) {
        out[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    return all_finite(out) ? SR800_OK : SR800_NOT_FINITE;
}

/* Indicator `joint` after an RK4 step of size h from x. */
static Sr800Result indicator_after(const Sr800Model *m, const int mode[2], const double x[4],
                                   const double tau[2], double h, int joint, double *g,
                                   double x_out[4])
{
    double gg[2];
    Sr800Result res = rk4(m, mode, x, tau, h, x_out);
    if (res == SR800_OK) {
        res = sr800_indicators(m, mode, x_out, tau, gg);
    }
    *g = gg[joint];
    return res;
}

/* The first step size at which indicator `joint` is < 0, bracketed within [lo, hi] to a
 * few ulps of the time by the Illinois variant of regula falsi. */
static Sr800Result locate_switch(const Sr800Model *m, const int mode[2], const double x[4],
                                 const double tau[2], double t, double hi, double g_lo,
                                 double g_hi, int joint, double *theta, long *budget)
{
    double lo = 0.0, x_trial[4];
    int side = 0;
    const double resolution = 4.0 * 2.220446049250313e-16 * fmax(1.0, fabs(t));
    for (int it = 0; it < MAX_ROOT_ITERATIONS && hi - lo > resolution; ++it) {
        if (--*budget < 0) {
            return SR800_WORK_LIMIT;
        }
        double trial = hi - g_hi * (hi - lo) / (g_hi - g_lo);
        if (!(trial > lo && trial < hi)) {
            trial = 0.5 * (lo + hi);
        }
        double g;
        const Sr800Result res = indicator_after(m, mode, x, tau, trial, joint, &g, x_trial);
        if (res != SR800_OK) {
            return res;
        }
        if (g < 0.0) {
            hi = trial;
            g_hi = g;
            if (side == -1) {
                g_lo *= 0.5;
            }
            side = -1;
        } else {
            lo = trial;
            g_lo = g;
            if (side == 1) {
                g_hi *= 0.5;
            }
            side = 1;
        }
    }
    *theta = hi;
    return SR800_OK;
}

/* The indicators at the start of a step: the previous step's end values when they are
 * still valid (same state, modes and torques), which saves a model evaluation a step. */
typedef struct {
    double g[2];
    int valid;
} IndicatorCache;

/* Advance from s->time towards target in one RK4 step, stopping at the first switch;
 * the work of locating it is taken from *budget (RK4 steps). */
static Sr800Result step_towards(const Sr800Model *m, Sr800HybridState *s, const double tau[2],
                                double target, const Sr800EventSink *sink,
                                IndicatorCache *cache, long *budget)
{
    const double h = target - s->time;
    double x1[4];
    Sr800Result res = rk4(m, s->mode, s->x, tau, h, x1);
    if (res != SR800_OK) {
        return res;
    }
    if (!m->smooth) {
        double g0[2], g1[2];
        if (cache->valid) {
            g0[0] = cache->g[0];
            g0[1] = cache->g[1];
        } else {
            res = sr800_indicators(m, s->mode, s->x, tau, g0);
        }
        if (res == SR800_OK) {
            res = sr800_indicators(m, s->mode, x1, tau, g1);
        }
        if (res != SR800_OK) {
            return res;
        }
        cache->g[0] = g1[0];
        cache->g[1] = g1[1];
        cache->valid = 1;
        double theta = h;
        int first = -1;
        for (int i = 0; i < 2; ++i) {
            if (g1[i] < 0.0) {
                double th = 0.0;
                if (g0[i] >= 0.0) {
                    res = locate_switch(m, s->mode, s->x, tau, s->time, h, g0[i], g1[i], i, &th,
                                        budget);
                    if (res != SR800_OK) {
                        return res;
                    }
                }
                if (first < 0 || th < theta) {
                    theta = th;
                    first = i;
                }
            }
        }
        if (first >= 0) {
            cache->valid = 0; /* the step stops short and the modes change */
            if (--*budget < 0) {
                return SR800_WORK_LIMIT;
            }
            if (theta > 0.0) {
                res = rk4(m, s->mode, s->x, tau, theta, x1);
                if (res != SR800_OK) {
                    return res;
                }
                for (int i = 0; i < 4; ++i) {
                    s->x[i] = x1[i];
                }
            }
            /* land exactly on target when the switch is within its last ulps */
            s->time = theta < h ? s->time + theta : target;
            double g[2];
            res = sr800_indicators(m, s->mode, s->x, tau, g);
            if (res != SR800_OK) {
                return res;
            }
            const int stopped[2] = {g[0] <= 0.0 || first == 0, g[1] <= 0.0 || first == 1};
            return settle_modes(m, s, tau, stopped, sink);
        }
    }
    for (int i = 0; i < 4; ++i) {
        s->x[i] = x1[i];
    }
    s->time = target;
    return SR800_OK;
}

/* Substeps of one stretch of length span: at least 1, as a double (inf on overflow). */
static double segment_substeps(double span, double h_max)
{
    const double n = ceil(span / h_max * (1.0 - 1e-12));
    return n < 1.0 ? 1.0 : n;
}

double sr800_substeps_needed(const double *v, double t0, double t_end)
{
    const double t_perturb = v[SR800_VR_t_perturb], h_max = v[SR800_VR_h_internal];
    if (t0 < t_perturb && t_perturb < t_end) {
        return segment_substeps(t_perturb - t0, h_max) +
               segment_substeps(t_end - t_perturb, h_max);
    }
    return segment_substeps(t_end - t0, h_max);
}

/* Integrate one stretch on which FP does not change, on a uniform grid of substeps. */
static Sr800Result advance_segment(const double *v, Sr800HybridState *s, const double tau[2],
                                   double t_end, const Sr800EventSink *sink, long *budget)
{
    const double t0 = s->time, span = t_end - t0;
    const double n_real = segment_substeps(span, v[SR800_VR_h_internal]);
    if (!(n_real <= SR800_MAX_SUBSTEPS)) {
        return SR800_WORK_LIMIT; /* also keeps the conversion below in range */
    }
    const long n = (long)n_real;
    const double h = span / (double)n;
    const Sr800Model m = sr800_model_at(v, s);
    IndicatorCache cache = {{0.0, 0.0}, 0};
    for (long k = 1; k <= n; ++k) {
        const double target = k == n ? t_end : t0 + (double)k * h;
        int stalls = 0;
        while (s->time < target) {
            const double before = s->time;
            const Sr800Result res = step_towards(&m, s, tau, target, sink, &cache, budget);
            if (res != SR800_OK) {
                return res;
            }
            stalls = s->time == before ? stalls + 1 : 0;
            if (stalls > MAX_SWITCHES_AT_ONE_TIME) {
                return SR800_EVENT_LIMIT;
            }
        }
    }
    return SR800_OK;
}

Sr800Result sr800_advance(const double *v, Sr800HybridState *s, const double tau[2],
                          double t_end, const Sr800EventSink *sink)
{
    if (!(sr800_substeps_needed(v, s->time, t_end) <= SR800_MAX_SUBSTEPS)) {
        return SR800_WORK_LIMIT;
    }
    long budget = SR800_MAX_SWITCH_WORK;
    Sr800Result res = sr800_refresh_modes(v, s, tau, sink);
    if (res != SR800_OK) {
        return res;
    }
    const double t_perturb = v[SR800_VR_t_perturb];
    if (!s->perturbed && t_perturb > s->time && t_perturb < t_end) {
        res = advance_segment(v, s, tau, t_perturb, sink, &budget);
        if (res != SR800_OK) {
            return res;
        }
        s->time = t_perturb;
        res = sr800_refresh_modes(v, s, tau, sink);
        if (res != SR800_OK) {
            return res;
        }
    }
    if (s->time < t_end) {
        res = advance_segment(v, s, tau, t_end, sink, &budget);
    }
    if (res == SR800_OK && !s->perturbed && s->time >= t_perturb) {
        res = sr800_refresh_modes(v, s, tau, sink);
    }
    return res;
}

Sr800Result sr800_event_indicators(const Sr800Model *m, const int mode[2], const double x[4],
                                   const double tau[2], double z[2])
{
    const Sr800Result res = sr800_indicators(m, mode, x, tau, z);
    if (res != SR800_OK || m->smooth) {
        return res;
    }
    for (int i = 0; i < 2; ++i) {
        z[i] += mode[i] == SR800_STUCK ? SR800_RELEASE_MARGIN : SR800_STOP_MARGIN;
    }
    return SR800_OK;
}

Sr800Result sr800_handle_state_event(const double *v, Sr800HybridState *s, const double tau[2],
                                     int *state_changed, const Sr800EventSink *sink)
{
    *state_changed = 0;
    s->perturbed = s->time >= v[SR800_VR_t_perturb];
    const Sr800Model m = sr800_model_at(v, s);
    if (m.smooth) {
        double M[3];
        return sr800_inertia(&m, s->x[1], M);
    }
    int stopped[2] = {0, 0};
    for (int i = 0; i < 2; ++i) {
        const double qd = s->x[2 + i];
        if (s->mode[i] == SR800_STUCK) {
            /* decided again at every event, since the torques may have jumped; unless the
             * importer has set the joint moving, when it slides the way it moves */
            slide_if_moving(s, i, sink);
        } else {
            /* a solver stops where the indicator crossed, past the rest point by up to
             * SR800_STOP_MARGIN: a velocity not in the sliding direction is rest */
            stopped[i] = (double)s->mode[i] * qd <= 0.0;
            *state_changed |= stopped[i] && qd != 0.0;
        }
    }
    return settle_modes(&m, s, tau, stopped, sink);
}
