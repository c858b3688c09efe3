/* SR-800 SCARA physics: kinematics, M, C, friction with stiction modes, derivatives, Jacobian. */
#ifndef SR800_PHYSICS_H
#define SR800_PHYSICS_H

#include "sr800_variables.h"

/* A joint's friction mode: sliding with velocity sign +1 or -1, or stuck (velocity 0). */
enum { SR800_STUCK = 0, SR800_SLIDE_POS = 1, SR800_SLIDE_NEG = -1 };

/* Why an evaluation failed; the state is left untouched when it does. */
typedef enum {
    SR800_OK = 0,
    SR800_NOT_POSITIVE_DEFINITE,
    SR800_NOT_FINITE,
    SR800_EVENT_LIMIT, /* friction switches without time advancing: a Zeno point */
    SR800_WORK_LIMIT   /* one call needed more work than its bound (sr800_integrator.h) */
} Sr800Result;

/* The continuous state x = (q1, q2, qd1, qd2) and what the derivatives need besides. */
typedef struct {
    const double *v;   /* every variable by value reference: parameters are read here */
    double fp;         /* inertia factor in force now: 1 before t_perturb, FP after */
    int smooth;        /* 1 when friction_eps > 0: tanh friction, no stiction modes */
} Sr800Model;

void sr800_forward_kinematics(const double *v, const double q[2], double *x, double *y);

/* J(q) = d(x, y)/d(q1, q2) of the forward kinematics, J[i][j] = d p_i / d q_j. */
void sr800_kinematic_jacobian(const double *v, const double q[2], double J[2][2]);

/* M(q2) with the active FP; returns SR800_NOT_POSITIVE_DEFINITE unless M11 > 0 and det M > 0. */
Sr800Result sr800_inertia(const Sr800Model *m, double q2, double M[3]);

/* qdd and the holding torque of each stuck joint (0 for sliding ones), in the given modes. */
Sr800Result sr800_accelerations(const Sr800Model *m, const int mode[2], const double x[4],
                                const double tau[2], double qdd[2], double hold[2]);

/* dx/dt = (qd, qdd) in the given modes. */
Sr800Result sr800_derivatives(const Sr800Model *m, const int mode[2], const double x[4],
                              const double tau[2], double dx[4]);

/* Analytic Jacobian of dx/dt with respect to (q1, q2, qd1, qd2, tau1, tau2), row-major 4 x 6,
 * in the given modes (the modes and signs are held fixed, as between events). */
Sr800Result sr800_jacobian(const Sr800Model *m, const int mode[2], const double x[4],
                           const double tau[2], double jac[4][6]);

/* Event indicators: sigma*qd_i for a sliding joint, fc_i - |hold_i| for a stuck one.
 * Both are positive between switches and cross zero at one. */
Sr800Result sr800_indicators(const Sr800Model *m, const int mode[2], const double x[4],
                             const double tau[2], double g[2]);

/* For each joint, the torque that holds it at rest with the other joint in its mode: the
 * quantity of every stick/slip decision (a held joint stays while it is within +-fc). */
Sr800Result sr800_holding_torques(const Sr800Model *m, const int mode[2], const double x[4],
                                  const double tau[2], double hold[2]);

/* Choose the modes of the joints marked in `decide` (whose velocities must be 0) together,
 * as the one consistent set (docs/model.md, "Stick and slip"): a stuck joint's holding
 * torque within [-fc, fc], the same test as its switching function, so the decision is never
 * contradicted at the instant it is made; a released joint slides the way its holding torque
 * exceeds fc. Candidates are tried stuck first, then +, then -, joint 1 before joint 2, and
 * the first consistent one is taken; a torque exactly at +-fc holds. Joints not marked keep
 * their mode.  When rounding leaves no candidate exactly consistent, the one whose stuck
 * joints all hold and whose releases miss their condition least is taken. */
Sr800Result sr800_decide_modes(const Sr800Model *m, const int decide[2], const double x[4],
                               const double tau[2], int mode[2]);

#endif
