"""The built-in control laws as pure functions on arrays, the one copy both loops run.

Each law is ``law(t, xc, y, r, p, dxc) -> (tau1, tau2)``: ``xc`` the controller state,
``y`` the measured ``[q1, q2, qd1, qd2, ...]``, ``r`` one reference row (columns of
:data:`scara_cosim.model.trajectory.COLUMNS`), ``p`` the law's parameter vector (gains and
nominal model, built by the controller's ``law_parameters``) and ``dxc`` where the law
writes the time derivative of its state. The Python master calls them on floats, lists
and tuples; the compiled loop (:mod:`scara_cosim.sim.compiled`) compiles the same source
with numba on float64 arrays. So they use only what both evaluate to the same IEEE
operations: float arithmetic, comparisons, ``abs`` and ``math`` functions, no ``**``.
"""

from __future__ import annotations

import math

from scara_cosim.model.dynamics import model_friction, model_inverse_dynamics
from scara_cosim.model.trajectory import (Q1D, Q1D_DDOT, Q1D_DOT, Q2D, Q2D_DDOT, Q2D_DOT, XD,
                                          XD_DDOT, XD_DOT, YD, YD_DDOT, YD_DOT)

__all__ = ["pd_law", "pdg_law", "id_law", "smcd_law", "smcd_task_law", "HELPERS",
           "PD_MODEL", "SMCD_MODEL", "SMCD_TASK_MODEL"]

#: Where the nominal model's coefficients start in each law's parameter vector.
PD_MODEL = 4          # kp1, kp2, kv1, kv2, then the model (PD+G and ID)
SMCD_MODEL = 14       # lp, li, ld, lp/ld, li/ld, delta/ld, beta (pairs), then the model
SMCD_TASK_MODEL = 16  # as SMCD, then singular_det, damping^2, then the model


def pd_law(t, xc, y, r, p, dxc):
    """PD, paper eq. 21: ``tau = Kv ed + Kp e``; p = (kp1, kp2, kv1, kv2)."""
    kp1, kp2, kv1, kv2 = p[0], p[1], p[2], p[3]
    return (kv1 * (r[Q1D_DOT] - y[2]) + kp1 * (r[Q1D] - y[0]),
            kv2 * (r[Q2D_DOT] - y[3]) + kp2 * (r[Q2D] - y[1]))


def pdg_law(t, xc, y, r, p, dxc):
    """PD with friction compensation, paper eq. 20: ``tau = Kv ed + Kp e + f(qd)``."""
    kp1, kp2, kv1, kv2 = p[0], p[1], p[2], p[3]
    f1, f2 = model_friction(p, PD_MODEL, y[2], y[3])
    return (kv1 * (r[Q1D_DOT] - y[2]) + kp1 * (r[Q1D] - y[0]) + f1,
            kv2 * (r[Q2D_DOT] - y[3]) + kp2 * (r[Q2D] - y[1]) + f2)


def id_law(t, xc, y, r, p, dxc):
    """Inverse dynamics, paper eq. 19: ``tau = M (qdd_d + Kv ed + Kp e) + C qd + f``."""
    kp1, kp2, kv1, kv2 = p[0], p[1], p[2], p[3]
    q2, qd1, qd2 = y[1], y[2], y[3]
    a1 = r[Q1D_DDOT] + kv1 * (r[Q1D_DOT] - qd1) + kp1 * (r[Q1D] - y[0])
    a2 = r[Q2D_DDOT] + kv2 * (r[Q2D_DOT] - qd2) + kp2 * (r[Q2D] - q2)
    return model_inverse_dynamics(p, PD_MODEL, q2, qd1, qd2, a1, a2)


def smcd_law(t, xc, y, r, p, dxc):
    """Joint-space SMCD, paper eq. 10-16; its state is the integral of e."""
    lp1, lp2, li1, li2, ld1, ld2 = p[0], p[1], p[2], p[3], p[4], p[5]
    pd1, pd2, id1, id2, kd1, kd2, b1, b2 = p[6], p[7], p[8], p[9], p[10], p[11], p[12], p[13]
    q2, qd1, qd2 = y[1], y[2], y[3]
    e1, e2 = r[Q1D] - y[0], r[Q2D] - q2
    ed1, ed2 = r[Q1D_DOT] - qd1, r[Q2D_DOT] - qd2
    s1 = lp1 * e1 + li1 * xc[0] + ld1 * ed1
    s2 = lp2 * e2 + li2 * xc[1] + ld2 * ed2
    a1 = pd1 * ed1 + id1 * e1 + r[Q1D_DDOT] + kd1 * s1 / (abs(s1) + b1)
    a2 = pd2 * ed2 + id2 * e2 + r[Q2D_DDOT] + kd2 * s2 / (abs(s2) + b2)
    dxc[0] = e1
    dxc[1] = e2
    return model_inverse_dynamics(p, SMCD_MODEL, q2, qd1, qd2, a1, a2)


def _task_acceleration(p, hx, hy, j11, j12, j21, j22):
    """Joint acceleration J^-1 h, damped least squares near the singularity."""
    det = j11 * j22 - j12 * j21
    det_min, damping2 = p[SMCD_MODEL], p[SMCD_MODEL + 1]  # after the surface gains
    if abs(det) >= det_min:
        return (j22 * hx - j12 * hy) / det, (j11 * hy - j21 * hx) / det
    ratio = det / det_min
    lam2 = damping2 * (1.0 - ratio * ratio)
    g11 = j11 * j11 + j12 * j12 + lam2
    g12 = j11 * j21 + j12 * j22
    g22 = j21 * j21 + j22 * j22 + lam2
    gdet = g11 * g22 - g12 * g12
    u1 = (g22 * hx - g12 * hy) / gdet
    u2 = (g11 * hy - g12 * hx) / gdet
    return j11 * u1 + j21 * u2, j12 * u1 + j22 * u2


def smcd_task_law(t, xc, y, r, p, dxc):
    """SMCD on the end-effector error; its state is the integral of the Cartesian error."""
    l1, l2 = p[SMCD_TASK_MODEL], p[SMCD_TASK_MODEL + 1]
    q1, q12 = y[0], y[0] + y[1]
    c1, s1, c12, s12 = math.cos(q1), math.sin(q1), math.cos(q12), math.sin(q12)
    x, yy = l1 * c1 + l2 * c12, l1 * s1 + l2 * s12
    q2, w1, w2 = y[1], y[2], y[3]
    w12 = w1 + w2
    # J = [[j11, j12], [j21, j22]]; its first column is (-y, x) of the FK.
    j11, j12, j21, j22 = -yy, -l2 * s12, x, l2 * c12
    ex, ey = r[XD] - x, r[YD] - yy
    evx = r[XD_DOT] - (j11 * w1 + j12 * w2)
    evy = r[YD_DOT] - (j21 * w1 + j22 * w2)
    sx = p[0] * ex + p[2] * xc[0] + p[4] * evx
    sy = p[1] * ey + p[3] * xc[1] + p[5] * evy
    ax = r[XD_DDOT] + p[6] * evx + p[8] * ex + p[10] * sx / (abs(sx) + p[12])
    ay = r[YD_DDOT] + p[7] * evy + p[9] * ey + p[11] * sy / (abs(sy) + p[13])
    # Subtract Jdot qd so that J qdd_c + Jdot qd = a_x.
    hx = ax + l1 * c1 * w1 * w1 + l2 * c12 * w12 * w12
    hy = ay + l1 * s1 * w1 * w1 + l2 * s12 * w12 * w12
    a1, a2 = _task_acceleration(p, hx, hy, j11, j12, j21, j22)
    dxc[0] = ex
    dxc[1] = ey
    return model_inverse_dynamics(p, SMCD_TASK_MODEL, q2, w1, w2, a1, a2)


#: Functions the laws call, which the compiled loop registers with numba.
HELPERS = (_task_acceleration,)
