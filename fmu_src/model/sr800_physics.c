/* SR-800 SCARA physics: the equations of docs/model.md, in modes for exact stiction. */
#include "sr800_physics.h"

#include <math.h>

#define P(name) (m->v[SR800_VR_##name])

void sr800_forward_kinematics(const double *v, const double q[2], double *x, double *y)
{
    const double l1 = v[SR800_VR_l1], l2 = v[SR800_VR_l2];
    *x = l1 * cos(q[0]) + l2 * cos(q[0] + q[1]);
    *y = l1 * sin(q[0]) + l2 * sin(q[0] + q[1]);
}

void sr800_kinematic_jacobian(const double *v, const double q[2], double J[2][2])
{
    const double l1 = v[SR800_VR_l1], l2 = v[SR800_VR_l2];
    const double s1 = sin(q[0]), c1 = cos(q[0]), s12 = sin(q[0] + q[1]);
    const double c12 = cos(q[0] + q[1]);
    J[0][0] = -(l1 * s1 + l2 * s12);
    J[0][1] = -l2 * s12;
    J[1][0] = l1 * c1 + l2 * c12;
    J[1][1] = l2 * c12;
}

Sr800Result sr800_inertia(const Sr800Model *m, double q2, double M[3])
{
    const double c2 = cos(q2);
    M[0] = P(M11_0) + P(M11_c2) * c2;
    M[1] = P(M12_0) * m->fp + P(M12_c2) * c2;
    M[2] = P(M22_0) * m->fp;
    if (!(M[0] > 0.0) || !(M[0] * M[2] - M[1] * M[1] > 0.0)) {
        return SR800_NOT_POSITIVE_DEFINITE;
    }
    return SR800_OK;
}

/* C(q, qd) qd, written out. */
static void coriolis_qd(const Sr800Model *m, const double x[4], double cqd[2])
{
    const double s2 = sin(x[1]), qd1 = x[2], qd2 = x[3];
    cqd[0] = (P(C11_0) - P(C11_s2) * s2 * qd2) * qd1 - P(C12_s2) * s2 * (qd1 + qd2) * qd2;
    cqd[1] = P(C21_s2) * s2 * qd1 * qd1 + P(C22_0) * qd2;
}

/* d(C qd)/d(q2, qd1, qd2) for both rows. */
static void coriolis_qd_jacobian(const Sr800Model *m, const double x[4], double d[2][3])
{
    const double s2 = sin(x[1]), c2 = cos(x[1]), qd1 = x[2], qd2 = x[3];
    d[0][0] = -P(C11_s2) * c2 * qd2 * qd1 - P(C12_s2) * c2 * (qd1 + qd2) * qd2;
    d[0][1] = P(C11_0) - P(C11_s2) * s2 * qd2 - P(C12_s2) * s2 * qd2;
    d[0][2] = -P(C11_s2) * s2 * qd1 - P(C12_s2) * s2 * (qd1 + 2.0 * qd2);
    d[1][0] = P(C21_s2) * c2 * qd1 * qd1;
    d[1][1] = 2.0 * P(C21_s2) * s2 * qd1;
    d[1][2] = P(C22_0);
}

static double coulomb_level(const Sr800Model *m, int i)
{
    return i == 0 ? P(fc1) : P(fc2);
}

/* Friction torque of a sliding joint and its derivative with respect to its velocity. */
static double friction(const Sr800Model *m, int i, int mode_i, double qd, double *dfdqd)
{
    const double fc = coulomb_level(m, i);
    if (m->smooth) {
        const double eps = P(friction_eps), th = tanh(qd / eps);
        *dfdqd = fc * (1.0 - th * th) / eps;
        return fc * th;
    }
    *dfdqd = 0.0;
    return fc * (double)mode_i;
}

static int is_stuck(const Sr800Model *m, const int mode[2], int i)
{
    return !m->smooth && mode[i] == SR800_STUCK;
}

Sr800Result sr800_accelerations(const Sr800Model *m, const int mode[2], const double x[4],
                                const double tau[2], double qdd[2], double hold[2])
{
    double M[3], cqd[2], r[2], dfd;
    Sr800Result res = sr800_inertia(m, x[1], M);
    if (res != SR800_OK) {
        return res;
    }
    coriolis_qd(m, x, cqd);
    r[0] = tau[0] - cqd[0];
    r[1] = tau[1] - cqd[1];
    const int stuck0 = is_stuck(m, mode, 0), stuck1 = is_stuck(m, mode, 1);
    hold[0] = hold[1] = 0.0;
    if (!stuck0 && !stuck1) {
        const double g0 = r[0] - friction(m, 0, mode[0], x[2], &dfd);
        const double g1 = r[1] - friction(m, 1, mode[1], x[3], &dfd);
        const double det = M[0] * M[2] - M[1] * M[1];
        qdd[0] = (M[2] * g0 - M[1] * g1) / det;
        qdd[1] = (M[0] * g1 - M[1] * g0) / det;
    } else if (stuck0 && !stuck1) {
        qdd[0] = 0.0;
        qdd[1] = (r[1] - friction(m, 1, mode[1], x[3], &dfd)) / M[2];
        hold[0] = r[0] - M[1] * qdd[1];
    } else if (!stuck0 && stuck1) {
        qdd[1] = 0.0;
        qdd[0] = (r[0] - friction(m, 0, mode[0], x[2], &dfd)) / M[0];
        hold[1] = r[1] - M[1] * qdd[0];
    } else {
        qdd[0] = qdd[1] = 0.0;
        hold[0] = r[0];
        hold[1] = r[1];
    }
    if (!isfinite(qdd[0]) || !isfinite(qdd[1])) {
        return SR800_NOT_FINITE;
    }
    return SR800_OK;
}

Sr800Result sr800_derivatives(const Sr800Model *m, const int mode[2], const double x[4],
                              const double tau[2], double dx[4])
{
    double qdd[2], hold[2];
    const Sr800Result res = sr800_accelerations(m, mode, x, tau, qdd, hold);
    if (res != SR800_OK) {
        return res;
    }
    dx[0] = x[2];
    dx[1] = x[3];
    dx[2] = qdd[0];
    dx[3] = qdd[1];
    return SR800_OK;
}

Sr800Result sr800_jacobian(const Sr800Model *m, const int mode[2], const double x[4],
                           const double tau[2], double jac[4][6])
{
    double M[3], qdd[2], hold[2], dcqd[2][3], df[2];
    Sr800Result res = sr800_accelerations(m, mode, x, tau, qdd, hold);
    if (res != SR800_OK) {
        return res;
    }
    sr800_inertia(m, x[1], M);
    coriolis_qd_jacobian(m, x, dcqd);
    friction(m, 0, mode[0], x[2], &df[0]);
    friction(m, 1, mode[1], x[3], &df[1]);
    for (int i = 0; i < 4; ++i) {
        for (int j = 0; j < 6; ++j) {
            jac[i][j] = 0.0;
        }
    }
    jac[0][2] = 1.0;
    jac[1][3] = 1.0;
    /* dg/dz for g = tau - C qd - f, columns (q1, q2, qd1, qd2, tau1, tau2); q1 never enters. */
    double dg[2][6] = {
        {0.0, -dcqd[0][0], -dcqd[0][1] - df[0], -dcqd[0][2], 1.0, 0.0},
        {0.0, -dcqd[1][0], -dcqd[1][1], -dcqd[1][2] - df[1], 0.0, 1.0},
    };
    const double s2 = sin(x[1]);
    const double dM11 = -P(M11_c2) * s2, dM12 = -P(M12_c2) * s2; /* dM22/dq2 = 0 */
    const int stuck0 = is_stuck(m, mode, 0), stuck1 = is_stuck(m, mode, 1);
    if (!stuck0 && !stuck1) {
        /* M qdd = g  =>  M dqdd = dg - dM qdd */
        const double det = M[0] * M[2] - M[1] * M[1];
        dg[0][1] -= dM11 * qdd[0] + dM12 * qdd[1];
        dg[1][1] -= dM12 * qdd[0];
        for (int j = 0; j < 6; ++j) {
            jac[2][j] = (M[2] * dg[0][j] - M[1] * dg[1][j]) / det;
            jac[3][j] = (M[0] * dg[1][j] - M[1] * dg[0][j]) / det;
        }
    } else if (stuck0 && !stuck1) {
        for (int j = 0; j < 6; ++j) {
            jac[3][j] = dg[1][j] / M[2];
        }
    } else if (!stuck0 && stuck1) {
        dg[0][1] -= dM11 * qdd[0];
        for (int j = 0; j < 6; ++j) {
            jac[2][j] = dg[0][j] / M[0];
        }
    }
    return SR800_OK;
}

Sr800Result sr800_indicators(const Sr800Model *m, const int mode[2], const double x[4],
                             const double tau[2], double g[2])
{
    double qdd[2], hold[2];
    const Sr800Result res = sr800_accelerations(m, mode, x, tau, qdd, hold);
    if (res != SR800_OK) {
        return res;
    }
    for (int i = 0; i < 2; ++i) {
        if (m->smooth) {
            g[i] = 1.0;
        } else if (mode[i] == SR800_STUCK) {
            g[i] = coulomb_level(m, i) - fabs(hold[i]);
        } else {
            g[i] = (double)mode[i] * x[2 + i];
        }
    }
    return SR800_OK;
}

Sr800Result sr800_holding_torques(const Sr800Model *m, const int mode[2], const double x[4],
                                  const double tau[2], double hold[2])
{
    for (int i = 0; i < 2; ++i) {
        int held[2] = {mode[0], mode[1]};
        double qdd[2], h[2];
        held[i] = SR800_STUCK;
        const Sr800Result res = sr800_accelerations(m, held, x, tau, qdd, h);
        if (res != SR800_OK) {
            return res;
        }
        hold[i] = h[i];
    }
    return SR800_OK;
}

/* How far a candidate mode set is from consistent: 0 when it is, and how much its sliding
 * joints miss their condition otherwise; *holds is 0 when a stuck joint's holding torque
 * is outside +-fc (the candidate is then never taken). */
static Sr800Result violation(const Sr800Model *m, const int decide[2], const double x[4],
                             const double tau[2], const int mode[2], double *amount, int *holds)
{
    double hold[2];
    const Sr800Result res = sr800_holding_torques(m, mode, x, tau, hold);
    if (res != SR800_OK) {
        return res;
    }
    *amount = 0.0;
    *holds = 1;
    for (int i = 0; i < 2; ++i) {
        const double fc = coulomb_level(m, i);
        if (!decide[i]) {
            continue;
        }
        if (mode[i] == SR800_STUCK) {
            /* the very test of sr800_indicators, so the decision is never contradicted */
            *holds &= fc - fabs(hold[i]) >= 0.0;
        } else {
            /* released from rest, the joint accelerates the way it slides exactly when
             * the torque it would need to be held exceeds fc that way: a difference of
             * two doubles, whose sign floating point gets right */
            const double excess = (double)mode[i] * hold[i] - fc;
            *amount += excess > 0.0 ? 0.0 : -excess + 1e-300;
        }
    }
    return SR800_OK;
}

Sr800Result sr800_decide_modes(const Sr800Model *m, const int decide[2], const double x[4],
                               const double tau[2], int mode[2])
{
    static const int options[3] = {SR800_STUCK, SR800_SLIDE_POS, SR800_SLIDE_NEG};
    if (m->smooth) {
        return SR800_OK;
    }
    int best[2] = {mode[0], mode[1]};
    double best_violation = INFINITY;
    for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) {
            if ((!decide[0] && a > 0) || (!decide[1] && b > 0)) {
                continue;
            }
            int trial[2] = {decide[0] ? options[a] : mode[0], decide[1] ? options[b] : mode[1]};
            double amount;
            int holds;
            const Sr800Result res = violation(m, decide, x, tau, trial, &amount, &holds);
            if (res != SR800_OK) {
                return res;
            }
            if (holds && amount == 0.0) {
                mode[0] = trial[0];
                mode[1] = trial[1];
                return SR800_OK;
            }
            /* a rounding tie with no exactly consistent set: never a stuck joint its own
             * indicator rejects, so the releases that come closest; all decided joints
             * released always qualifies */
            if (holds && amount < best_violation) {
                best_violation = amount;
                best[0] = trial[0];
                best[1] = trial[1];
            }
        }
    }
    mode[0] = best[0];
    mode[1] = best[1];
    return SR800_OK;
}
