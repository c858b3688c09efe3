/* Hybrid fixed-step RK4 for the SR-800: stick/slip switches located inside the step. */
#ifndef SR800_INTEGRATOR_H
#define SR800_INTEGRATOR_H

#include "sr800_physics.h"

/* Everything that evolves in time; copied whole by get/set FMU state. */
typedef struct {
    double time;
    double x[4];       /* q1, q2, qd1, qd2 */
    int mode[2];       /* friction mode per joint */
    int perturbed;     /* FP in force: time >= t_perturb, as of the last refresh or event */
} Sr800HybridState;

/* Bounds on the work of one sr800_advance call (documented in docs/fmu.md): the substeps
 * of its grid, and the RK4 steps spent locating friction switches inside them.  At about
 * 0.3 us a substep this keeps any call well under a second. */
#define SR800_MAX_SUBSTEPS 100000
#define SR800_MAX_SWITCH_WORK 100000

/* Model-exchange event indicators are the switching functions of sr800_indicators
 * shifted by these margins (hysteresis), so that right after any switch each indicator
 * is strictly positive and a root finder sees the next switch as a clean sign change:
 * a stuck joint is released once |hold| exceeds fc by SR800_RELEASE_MARGIN, a sliding
 * joint stops once it has reversed by SR800_STOP_MARGIN (its velocity is then set to 0).
 * Co-simulation locates the unshifted switches to a few ulps of the time. */
#define SR800_RELEASE_MARGIN 1e-9 /* N.m */
#define SR800_STOP_MARGIN 1e-9    /* rad/s */

/* Told of every mode switch, so the FMI layer can log it. */
typedef void (*Sr800EventHook)(void *context, double time, int joint, int old_mode, int new_mode);

typedef struct {
    Sr800EventHook hook;   /* may be NULL */
    void *context;
} Sr800EventSink;

/* The model view of the state now (FP in force or not, smooth friction or not). */
Sr800Model sr800_model_at(const double *v, const Sr800HybridState *s);

/* Put FP in force when time >= t_perturb (and out of force before it: both are tunable)
 * and give every joint at rest its consistent mode.  Call after initialisation, after
 * the inputs change and after a parameter change. */
Sr800Result sr800_refresh_modes(const double *v, Sr800HybridState *s, const double tau[2],
                                const Sr800EventSink *sink);

/* How many substeps sr800_advance takes from t0 to t_end (> t0) with the current
 * parameters, as a double (inf when the quotient overflows): a caller refuses a step
 * above SR800_MAX_SUBSTEPS before any work is done. */
double sr800_substeps_needed(const double *v, double t0, double t_end);

/* Integrate from s->time to t_end with torques held at tau, in RK4 steps of at most
 * v[h_internal] that end exactly on t_end and on t_perturb.  On failure s holds the last
 * state that was computed successfully (s->time says when); SR800_WORK_LIMIT when the
 * step needs more than SR800_MAX_SUBSTEPS substeps (nothing is done then) or locating
 * its switches more than SR800_MAX_SWITCH_WORK RK4 steps. */
Sr800Result sr800_advance(const double *v, Sr800HybridState *s, const double tau[2],
                          double t_end, const Sr800EventSink *sink);

/* Model-exchange event indicators: sr800_indicators shifted by the margins above. */
Sr800Result sr800_event_indicators(const Sr800Model *m, const int mode[2], const double x[4],
                                   const double tau[2], double z[2]);

/* Mode switches at a model-exchange event, by the same decision as co-simulation: a
 * stuck joint is decided again (the torques may have changed), a sliding joint whose
 * velocity is no longer in its sliding direction has come to rest (its velocity is set
 * to exactly 0) and is decided; then, as in co-simulation, joints are switched until no
 * switching function is negative.  *state_changed tells whether x was modified. */
Sr800Result sr800_handle_state_event(const double *v, Sr800HybridState *s, const double tau[2],
                                     int *state_changed, const Sr800EventSink *sink);

#endif
