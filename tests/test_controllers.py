"""Tests of the controllers, the numpy plant model and the designed closed-loop error dynamics.

The closed-loop tests integrate the nominal plant, written again below independently of
``scara_cosim.model.dynamics`` (sliding friction, sign(0) = 0), with solve_ivp (DOP853,
rtol 1e-10, atol 1e-12) on the flower reference, from a small initial error. With an
exact model:

- inverse dynamics gives ``e'' + Kv e' + Kp e = 0`` per joint;
- SMCD gives ``s' = -delta s / (|s| + beta)`` per axis, whose solution is
  ``|s| + beta ln|s| = |s0| + beta ln|s0| - delta t`` with s keeping its sign, i.e.
  ``|s| = beta W(exp((|s0| + beta ln|s0| - delta t) / beta) / beta)`` (Lambert W), and
  ``s0 = lp e0 + ld ed0`` because the integral starts at 0;
- started on the surface (``ed0 = -lp e0 / ld`` so s0 = 0), s stays 0 and the error obeys
  ``ld e'' + lp e' + li e = 0``.

The friction the controllers add and the friction of the plant use the same sign(qd), so
they cancel exactly and velocity zero crossings cannot spoil these identities. The
observed deviations are ~1e-12 rad on errors and ~1e-15 on s; the stated tolerances are
1e-9 rad (m for the task-space variant) and 1e-10. A model error as small as C21 = 0.0954
instead of 0.3418 in the controller moves the ID error by 3e-6 rad, so they are sharp.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.special import lambertw

from scara_cosim import nominal_parameters
from scara_cosim.control.base import Controller
from scara_cosim.control.joint_space import InverseDynamics, PD, PDFrictionCompensation
from scara_cosim.control.registry import CONTROLLERS, make_controller
from scara_cosim.control.sliding_mode import SlidingModeDynamic, TaskSpaceSlidingMode
from scara_cosim.model.kinematics import forward_kinematics, inverse_kinematics, jacobian
from scara_cosim.model.dynamics import (
    NominalModel,
    coriolis_times_qd,
    forward_dynamics,
    friction,
    inertia_matrix,
    inverse_dynamics,
)
from scara_cosim.model.trajectory import COLUMN_INDEX, FlowerTrajectory

P = nominal_parameters()
FLOWER = FlowerTrajectory()
ERR_TOL = 1e-9
S_TOL = 1e-10


def _row(**values: float) -> list[float]:
    row = [0.0] * 12
    for name, v in values.items():
        row[COLUMN_INDEX[name]] = v
    return row


# --- independent plant (docs/model.md, written from the parameter names) --------------

def _plant_qdd(q, qd, tau):
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    m11 = P.M11_0 + P.M11_c2 * c2
    m12 = P.FP * P.M12_0 + P.M12_c2 * c2
    m22 = P.FP * P.M22_0
    c11 = P.C11_0 - P.C11_s2 * s2 * qd[1]
    c12 = -P.C12_s2 * s2 * (qd[0] + qd[1])
    c21 = P.C21_s2 * s2 * qd[0]
    c22 = P.C22_0
    b1 = tau[0] - (c11 * qd[0] + c12 * qd[1]) - P.fc1 * np.sign(qd[0])
    b2 = tau[1] - (c21 * qd[0] + c22 * qd[1]) - P.fc2 * np.sign(qd[1])
    inv_det = 1.0 / (m11 * m22 - m12 * m12)
    return (m22 * b1 - m12 * b2) * inv_det, (m11 * b2 - m12 * b1) * inv_det


def _closed_loop(ctrl: Controller, q0, qd0, t_eval):
    def rhs(t, x):
        y, xc = x[:4], x[4:]
        r = FLOWER.reference_row(t, P)
        tau = ctrl.torque(t, xc, y, r)
        qdd = _plant_qdd(y[:2], y[2:], tau)
        return [y[2], y[3], qdd[0], qdd[1], *ctrl.state_derivative(t, xc, y, r)]

    x0 = np.concatenate((q0, qd0, ctrl.initial_state()))
    sol = solve_ivp(rhs, (t_eval[0], t_eval[-1]), x0, method="DOP853", t_eval=t_eval,
                    rtol=1e-10, atol=1e-12)
    assert sol.success, sol.message
    return sol.y.T, FLOWER.joint_references(t_eval, P).rows


def _free_response(a2: float, a1: float, a0: float, e0: float, ed0: float, t: np.ndarray):
    """Solution of a2 e'' + a1 e' + a0 e = 0 with distinct roots (real or complex)."""
    disc = np.sqrt(complex(a1 * a1 - 4.0 * a2 * a0))
    r1, r2 = (-a1 - disc) / (2 * a2), (-a1 + disc) / (2 * a2)
    c2 = (ed0 - r1 * e0) / (r2 - r1)
    c1 = e0 - c2
    return np.real(c1 * np.exp(r1 * t) + c2 * np.exp(r2 * t))


def _surface_solution(s0: float, beta: float, delta: float, t: np.ndarray) -> np.ndarray:
    k = abs(s0) + beta * math.log(abs(s0))
    mag = beta * np.real(lambertw(np.exp((k - delta * t) / beta - math.log(beta))))
    return math.copysign(1.0, s0) * mag


# --- plant model ------------------------------------------------------------------------

def test_model_uses_spec_numbers():
    q2 = np.array([0.0, 1.1, np.pi])
    c2 = np.cos(q2)
    m = inertia_matrix(q2, P, fp=3.0)
    np.testing.assert_allclose(m[:, 0, 0], 1.7277 + 0.1908 * c2, rtol=1e-15)
    np.testing.assert_allclose(m[:, 0, 1], 0.0918 * 3.0 + 0.0954 * c2, rtol=1e-15)
    np.testing.assert_allclose(m[:, 1, 0], m[:, 0, 1], rtol=0, atol=0)
    np.testing.assert_allclose(m[:, 1, 1], 0.9184 * 3.0, rtol=1e-15)
    q, qd = np.array([0.3, 0.7]), np.array([-1.2, 0.4])
    s2 = math.sin(0.7)
    cqd = [(31.8192 - 0.0954 * s2 * 0.4) * -1.2 - 0.0954 * s2 * (-0.8) * 0.4,
           0.3418 * s2 * -1.2 * -1.2 + 12.578 * 0.4]
    np.testing.assert_allclose(coriolis_times_qd(q, qd, P), cqd, rtol=1e-14)
    np.testing.assert_allclose(friction(np.array([-1.0, 0.0]), P), [-1.0256, 0.0], rtol=0, atol=0)


def test_forward_dynamics_against_hand_written_solve():
    rng = np.random.default_rng(1)
    q = rng.uniform(-3, 3, (200, 2))
    qd = rng.uniform(-2, 2, (200, 2))
    tau = rng.uniform(-50, 50, (200, 2))
    expected = np.array([_plant_qdd(a, b, c) for a, b, c in zip(q, qd, tau)])
    np.testing.assert_allclose(forward_dynamics(q, qd, tau, P), expected, rtol=1e-12, atol=1e-12)
    model = NominalModel(P)
    scalar = np.array([model.forward_dynamics(a[1], b[0], b[1], c[0], c[1])
                       for a, b, c in zip(q, qd, tau)])
    np.testing.assert_allclose(scalar, expected, rtol=1e-12, atol=1e-12)
    # inverse_dynamics undoes forward_dynamics, with FP and smooth friction as well.
    for params in (P, dataclasses.replace(P, FP=2.5, friction_eps=0.05)):
        qdd = forward_dynamics(q, qd, tau, params)
        np.testing.assert_allclose(inverse_dynamics(q, qd, qdd, params), tau, rtol=0, atol=1e-11)
        m = NominalModel(params)
        back = [m.inverse_dynamics(a[1], b[0], b[1], c[0], c[1]) for a, b, c in zip(q, qd, qdd)]
        np.testing.assert_allclose(back, tau, rtol=0, atol=1e-11)


def test_model_smooth_friction_is_tanh():
    params = dataclasses.replace(P, friction_eps=0.01)
    qd = np.array([[0.005, -0.02]])
    expected = [[1.0256 * math.tanh(0.5), 1.7842 * math.tanh(-2.0)]]
    np.testing.assert_allclose(friction(qd, params), expected, rtol=1e-15)
    np.testing.assert_allclose([NominalModel(params).friction(0.005, -0.02)], expected, rtol=1e-15)


# --- control laws -------------------------------------------------------------------------

Y = [0.1, 0.2, 0.3, -0.4]
R = _row(q1d=0.15, q2d=0.1, q1d_dot=0.5, q2d_dot=-0.2)


def test_pd_torque_hand_computed():
    # e = (0.05, -0.1), ed = (0.2, 0.2): tau = 10 ed + 40 e = (4, -2).
    tau = PD().torque(0.0, (), Y, R)
    assert type(tau) is tuple and all(type(v) is float for v in tau)
    np.testing.assert_allclose(tau, (4.0, -2.0), rtol=0, atol=1e-13)
    # Scalar gains apply to both joints; the numpy row gives the same numbers.
    np.testing.assert_allclose(PD(kp=1.0, kv=2.0).torque(0.0, (), np.array(Y), np.array(R)),
                               (0.45, 0.3), rtol=0, atol=1e-15)


def test_pdg_adds_friction_of_measured_velocity():
    # kp = (40, 20), kv = (20, 14): (20*0.2 + 40*0.05, 14*0.2 - 20*0.1) + (fc1, -fc2).
    tau = PDFrictionCompensation().torque(0.0, (), Y, R)
    np.testing.assert_allclose(tau, (6.0 + P.fc1, 0.8 - P.fc2), rtol=0, atol=1e-13)


def _surface_rate(ctrl: Controller, t: float, xc, y, h: float = 1e-5) -> np.ndarray:
    """ds/dt of the controller's own surface along the closed loop with the independent plant.

    A central difference of ``ctrl.sliding_surface`` along the flow: the state moves by
    (qd, qdd) with qdd from the independent plant under the controller's torque, the
    integral state by ``state_derivative``, the reference with time. No formula of the law.
    """
    r = FLOWER.reference_row(t, P)
    qdd = _plant_qdd(y[:2], y[2:], ctrl.torque(t, xc, y, r))
    y_rate = np.array([y[2], y[3], qdd[0], qdd[1]])
    xc_rate = np.array(ctrl.state_derivative(t, xc, y, r))
    y, xc = np.asarray(y, float), np.asarray(xc, float)

    def surface(k: float) -> np.ndarray:
        return np.array(ctrl.sliding_surface(xc + k * h * xc_rate, y + k * h * y_rate,
                                             FLOWER.reference_row(t + k * h, P)))
    return (surface(1.0) - surface(-1.0)) / (2.0 * h)


def _reaching_law(ctrl: Controller, s: np.ndarray) -> np.ndarray:
    g = ctrl.gains()
    return -np.array(g["delta"]) * s / (np.abs(s) + np.array(g["beta"]))


def test_inverse_dynamics_torque_gives_its_error_dynamics():
    """With the exact model (the independent plant) e'' + Kv e' + Kp e = 0 at any state."""
    kp, kv = np.array([40.0, 30.0]), np.array([10.0, 9.0])
    r = FLOWER.reference_row(17.0, P)
    e, ed = r[0:2] - np.array(Y[:2]), r[2:4] - np.array(Y[2:])
    qdd = _plant_qdd(Y[:2], Y[2:], InverseDynamics(kp=kp, kv=kv).torque(17.0, (), Y, r))
    edd = r[4:6] - np.array(qdd)
    np.testing.assert_allclose(edd + kv * ed + kp * e, 0.0, rtol=0, atol=1e-12)


@pytest.mark.parametrize(("ctrl", "y"), [
    (SlidingModeDynamic(), Y),
    (SlidingModeDynamic(lp=(0.3, 2.0), li=(50.0, 10.0), ld=(0.5, 0.8), beta=(0.6, 0.2),
                        delta=(1.2, 3.0)), Y),
    (TaskSpaceSlidingMode(lp=(0.2, 0.1), li=(50, 70)), [0.1, 0.9, 0.3, -0.4]),  # |det J| 0.12
], ids=["smcd", "smcd-per-joint", "smcd-task"])
def test_sliding_mode_torque_gives_the_reaching_law(ctrl, y):
    """With the exact model s' = -delta s / (|s| + beta) at any state, s far from 0 too."""
    xc = np.array([0.01, -0.02])
    r = FLOWER.reference_row(17.0, P)
    s = np.array(ctrl.sliding_surface(xc, y, r))
    assert np.all(np.abs(s) > 0.05)  # the reaching law is far from linear here
    np.testing.assert_allclose(_surface_rate(ctrl, 17.0, xc, y), _reaching_law(ctrl, s),
                               rtol=1e-9, atol=0)  # measured 6e-12 to 1.6e-11


def test_sliding_mode_state_is_the_error_integral():
    smc = SlidingModeDynamic()
    xc = np.array([0.01, -0.02])
    r = FLOWER.reference_row(17.0, P)
    np.testing.assert_allclose(smc.state_derivative(0.0, xc, Y, r), r[0:2] - np.array(Y[:2]),
                               rtol=1e-15)
    task = TaskSpaceSlidingMode()
    np.testing.assert_allclose(task.state_derivative(0.0, xc, Y, r),
                               r[6:8] - forward_kinematics(np.array(Y[:2]), P), rtol=1e-14)
    # Pure functions: same answer twice, the state array untouched.
    assert smc.torque(0.0, xc, Y, r) == smc.torque(0.0, xc, Y, r)
    np.testing.assert_array_equal(xc, [0.01, -0.02])


def test_task_space_damped_inverse_is_continuous_at_its_threshold():
    ctrl = TaskSpaceSlidingMode(singular_det=0.05)
    r = FLOWER.reference_row(3.0, P)
    q2 = math.asin(0.05 / (P.l1 * P.l2))
    below = ctrl.torque(0.0, [0.0, 0.0], [0.2, q2 - 1e-9, 0.1, -0.2], r)
    above = ctrl.torque(0.0, [0.0, 0.0], [0.2, q2 + 1e-9, 0.1, -0.2], r)
    np.testing.assert_allclose(below, above, rtol=1e-6)


def test_task_space_is_finite_at_the_stretched_start():
    # The runs start at q = (0, 0), where J is singular: the damped inverse must hold.
    r = FLOWER.reference_row(0.0, P)
    tau = TaskSpaceSlidingMode().torque(0.0, [0.0, 0.0], [0.0, 0.0, 0.0, 0.0], r)
    assert all(math.isfinite(v) for v in tau)


def test_registry_and_interface():
    assert set(CONTROLLERS) == {"pd", "pdg", "id", "smcd", "smcd-task"}
    for name, cls in CONTROLLERS.items():
        ctrl = make_controller(name)
        assert isinstance(ctrl, cls) and ctrl.name == name
        assert ctrl.initial_state().shape == (ctrl.n_states,)
        assert len(ctrl.state_derivative(0.0, ctrl.initial_state(), Y, R)) == ctrl.n_states
    assert make_controller("smcd", lp=0.2).gains()["lp"] == (0.2, 0.2)
    assert SlidingModeDynamic.n_states == 2 and PD.n_states == 0


@pytest.mark.parametrize(
    ("name", "gains", "match"),
    [
        ("pd", {"kp": (40, -1)}, r"kp\[1\]=-1"),
        ("pd", {"kv": (float("nan"), 10)}, r"kv\[0\]=nan"),
        ("pdg", {"kp": (1, 2, 3)}, r"kp=\(1, 2, 3\)"),
        ("id", {"kv": "fast"}, r"kv\[0\]='fast' is not a number"),
        ("smcd", {"ld": 0.0}, r"ld\[0\]=0.0"),
        ("smcd", {"beta": -0.6}, r"beta\[0\]=-0.6"),
        ("smcd", {"delta": float("inf")}, r"delta\[0\]=inf"),
        ("smcd", {"li": -70.0}, r"li\[0\]=-70.0"),
        ("smcd-task", {"damping": 0.0}, r"damping\[0\]=0.0"),
        ("pd", {"lp": 1.0}, r"'lp'"),
        ("pid", {}, r"'pid'"),
    ],
)
def test_bad_gains_raise_naming_the_value(name, gains, match):
    with pytest.raises(ValueError, match=match):
        make_controller(name, **gains)


# --- designed closed-loop error dynamics ------------------------------------------------

T_EVAL = np.linspace(0.0, 2.0, 201)


def _start(e0, ed0, t0=0.0):
    r = FLOWER.reference_row(t0, P)
    return r[0:2] - np.asarray(e0), r[2:4] - np.asarray(ed0)


def test_inverse_dynamics_error_follows_its_linear_design():
    e0, ed0 = np.array([1e-3, -1e-3]), np.array([0.0, 2e-3])
    x, ref = _closed_loop(InverseDynamics(), *_start(e0, ed0), T_EVAL)
    e = ref[:, 0:2] - x[:, 0:2]
    for i in range(2):
        expected = _free_response(1.0, 10.0, 40.0, e0[i], ed0[i], T_EVAL)
        np.testing.assert_allclose(e[:, i], expected, rtol=0, atol=ERR_TOL)


def test_smcd_surface_obeys_its_reaching_law():
    # Large velocity error so that s/(|s| + beta) is far from linear; both signs.
    e0, ed0 = np.array([1e-3, -2e-3]), np.array([0.8, -0.5])
    ctrl = SlidingModeDynamic()
    x, ref = _closed_loop(ctrl, *_start(e0, ed0), T_EVAL)
    s = np.array([ctrl.sliding_surface(xk[4:], xk[:4], rk) for xk, rk in zip(x, ref)])
    for i in range(2):
        s0 = 0.1 * e0[i] + 0.5 * ed0[i]
        np.testing.assert_allclose(s[:, i], _surface_solution(s0, 0.6, 1.2, T_EVAL),
                                   rtol=0, atol=S_TOL)


@pytest.mark.parametrize(("lp", "li", "ld"), [(0.1, 70.0, 0.5), (20.0, 70.0, 0.5)])
def test_smcd_error_on_the_surface_follows_eq_18(lp, li, ld):
    e0 = np.array([1e-3, -1e-3])
    ed0 = -lp * e0 / ld  # s(0) = lp e0 + ld ed0 = 0
    ctrl = SlidingModeDynamic(lp=lp, li=li, ld=ld)
    x, ref = _closed_loop(ctrl, *_start(e0, ed0), T_EVAL)
    e = ref[:, 0:2] - x[:, 0:2]
    s = np.array([ctrl.sliding_surface(xk[4:], xk[:4], rk) for xk, rk in zip(x, ref)])
    np.testing.assert_allclose(s, 0.0, rtol=0, atol=S_TOL)
    for i in range(2):
        expected = _free_response(ld, lp, li, e0[i], ed0[i], T_EVAL)
        np.testing.assert_allclose(e[:, i], expected, rtol=0, atol=ERR_TOL)


def test_task_space_smcd_cartesian_error_on_the_surface_follows_eq_18():
    ctrl = TaskSpaceSlidingMode()
    r = FLOWER.reference_row(0.0, P)
    ex0 = np.array([1e-3, -5e-4])
    evx0 = -0.1 * ex0 / 0.5
    q0 = inverse_kinematics(*(r[6:8] - ex0), P)
    qd0 = np.linalg.solve(jacobian(q0, P), r[8:10] - evx0)
    x, ref = _closed_loop(ctrl, q0, qd0, T_EVAL)
    ex = ref[:, 6:8] - forward_kinematics(x[:, 0:2], P)
    for i in range(2):
        expected = _free_response(0.5, 0.1, 70.0, ex0[i], evx0[i], T_EVAL)
        np.testing.assert_allclose(ex[:, i], expected, rtol=0, atol=ERR_TOL)
