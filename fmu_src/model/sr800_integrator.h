/* Hybrid fixed-step RK4 for the SR-800: stick/slip switches located inside the step. */
#ifndef SR800_INTEGRATOR_H
#define SR800_INTEGRATOR_H

#include "sr800_physics.h"

/* Everything that evolves in time; copied whole by get/set FMU state. */
typedef struct {
    double time;
    double x[4];       /* q1, q2, qd1, qd2 */
    int mode[2];       /* friction mode per joint */
    int perturbed;     /* 1 once time >= t_perturb: FP in force */
} Sr800HybridState;

/* Told of every mode switch, so the FMI layer can log it. */
typedef void (*Sr800EventHook)(void *context, double time, int joint, int old_mode, int new_mode);

typedef struct {
    Sr800EventHook hook;   /* may be NULL */
    void *context;
} Sr800EventSink;

/* The model view of the state now (FP in force or not, smooth friction or not). */
Sr800Model sr800_model_at(const double *v, const Sr800HybridState *s);

/* Apply FP once time >= t_perturb and give every joint at rest its consistent mode.
 * Call after initialisation, after the inputs change and after a parameter change. */
Sr800Result sr800_refresh_modes(const double *v, Sr800HybridState *s, const double tau[2],
                                const Sr800EventSink *sink);

/* Integrate from s->time to t_end with torques held at tau, in RK4 steps of at most
 * v[h_internal] that end exactly on t_end and on t_perturb.  On failure s holds the last
 * state that was computed successfully (s->time says when). */
Sr800Result sr800_advance(const double *v, Sr800HybridState *s, const double tau[2],
                          double t_end, const Sr800EventSink *sink);

/* Mode switches at an event found by a model-exchange solver: joints whose indicator is
 * <= 0 (within tol for velocities) are switched; a velocity reaching 0 is set to exactly 0.
 * *state_changed tells whether x was modified. */
Sr800Result sr800_handle_state_event(const double *v, Sr800HybridState *s, const double tau[2],
                                     double velocity_tol, int *state_changed,
                                     const Sr800EventSink *sink);

#endif
