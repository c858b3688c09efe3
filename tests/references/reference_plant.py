"""Independent high-accuracy reference of the SR-800 plant ODE (docs/model.md) with exact stiction, to test the FMU against.

The plant's equations and its friction-mode decision are :mod:`references.plant_dynamics`;
this module integrates them, mode by mode between events, under zero-order-hold torques,
and holds the accuracy case and two simpler schemes to compare with.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import numpy as np
from scipy.integrate import solve_ivp

from references.plant_dynamics import Plant, coefficients

__all__ = [
    "RTOL",
    "ATOL",
    "ACCURACY_CASE",
    "ModeEvent",
    "ReferenceResult",
    "accuracy_case_torque",
    "coefficients",
    "holding_torques",
    "simulate_reference",
    "simulate_reference_full",
    "simulate_smooth",
    "simulate_naive_rk4",
]

RTOL = 1e-10
ATOL = 1e-12

ACCURACY_CASE = {"q0": (0.3, -0.5), "qd0": (0.0, 0.0), "dt": 1e-3, "t_end": 10.0}
"""The FMU accuracy case: start pose, start velocity, communication step and length."""

TorqueFn = Callable[[float], Sequence[float]]


def accuracy_case_torque(t: float) -> tuple[float, float]:
    """Return the accuracy-case torques (tau1, tau2) at time ``t``.

    Parameters
    ----------
    t : float
        Communication point ``k * dt``; the torque is held from there for one step.

    Returns
    -------
    tuple of float
        ``(2 sin(1.3 t), 1.5 cos(0.7 t) + 0.3)`` in N.m, with the same libm as C.
    """
    return 2.0 * math.sin(1.3 * t), 1.5 * math.cos(0.7 * t) + 0.3


@dataclasses.dataclass(frozen=True)
class ModeEvent:
    """One change of a joint's friction mode.

    Attributes
    ----------
    t : float
        Time of the change.
    joint : int
        0 for joint 1, 1 for joint 2.
    kind : str
        "stick" (sliding to stuck), "slip" (stuck to sliding) or "reverse" (sliding
        through zero velocity into the other direction without sticking).
    """

    t: float
    joint: int
    kind: str


@dataclasses.dataclass(frozen=True)
class ReferenceResult:
    """Result of :func:`simulate_reference_full`.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Communication points ``k * dt``.
    states : ndarray, shape (N, 4)
        ``(q1, q2, qd1, qd2)`` at each point.
    modes : ndarray of int, shape (N, 2)
        Friction mode of each joint in force just after each point: 0 stuck, +1 / -1
        sliding with friction +fc / -fc. The last row repeats the mode at the end.
    events : tuple of ModeEvent
        Every mode change, in time order.
    """

    t: np.ndarray
    states: np.ndarray
    modes: np.ndarray
    events: tuple[ModeEvent, ...]

    def count(self, kind: str, joint: int | None = None) -> int:
        """Return how many events of ``kind`` (optionally of one joint) happened."""
        return sum(1 for e in self.events if e.kind == kind and (joint is None or e.joint == joint))


def _log_changes(log: list, t: float, old, new) -> None:
    for i in (0, 1):
        if old[i] == new[i]:
            continue
        kind = "stick" if new[i] == 0 else "slip" if old[i] == 0 else "reverse"
        log.append(ModeEvent(t, i, kind))


def _integrate_mode_segments(plant: Plant, ta, tb, y, tau, fp, mode, log):
    """Integrate the hybrid system over [ta, tb] at constant torque.

    Returns
    -------
    y : ndarray
        State at ``tb``.
    mode, first : tuple of int
        Mode at ``tb`` and mode decided at ``ta``.
    """
    t, forced, stalls, first = ta, (0, 0), 0, None
    eps_t = 4.0 * np.finfo(float).eps * max(1.0, abs(tb))
    while True:
        new = plant.decide(y, tau, fp, forced)
        _log_changes(log, t, mode, new)
        mode, forced = new, (0, 0)
        first = mode if first is None else first
        if tb - t <= eps_t:
            return y, mode, first
        if mode == (0, 0):
            # Both stuck: the holding torque is tau itself (C qd = 0), constant until tb.
            return y, mode, first
        funcs, meaning = plant.events(mode)
        sol = solve_ivp(plant.rhs, (t, tb), y, method="DOP853", rtol=RTOL, atol=ATOL,
                        events=funcs, args=(tau[0], tau[1], fp, mode[0], mode[1], t,
                                            y[2] == 0.0, y[3] == 0.0))
        if sol.status < 0:
            raise RuntimeError(f"solve_ivp failed at t={t!r}: {sol.message}")
        t_new, y = float(sol.t[-1]), sol.y[:, -1].copy()
        if sol.status == 0:
            return y, mode, first
        stalls = stalls + 1 if t_new - t <= eps_t else 0
        if stalls > 8:
            raise RuntimeError(f"mode switching stalls at t={t!r} (mode {mode})")
        t = t_new
        fired = [k for k, te in enumerate(sol.t_events) if len(te) and te[-1] == t_new]
        for k in fired:
            joint, sigma = meaning[k]
            if sigma == 0:
                y[2 + joint] = 0.0  # the root is zero only to tolerance; make rest exact
            else:
                forced = tuple(sigma if j == joint else forced[j] for j in (0, 1))


def _grid(t_end: float, dt: float) -> int:
    n = int(round(t_end / dt))
    if n < 1 or abs(n * dt - t_end) > 1e-9 * max(1.0, t_end):
        raise ValueError(f"t_end={t_end!r} is not a whole number of steps dt={dt!r}")
    return n


def _pieces(t0: float, t1: float, t_perturb: float):
    """Split [t0, t1] at t_perturb; FP acts for t >= t_perturb, as in the FMU."""
    if t0 < t_perturb < t1:
        return ((t0, t_perturb), (t_perturb, t1))
    return ((t0, t1),)


def simulate_reference_full(torque_fn: TorqueFn, t_end: float, dt: float, q0, qd0=(0.0, 0.0),
                            params=None, fp: float = 1.0, t_perturb: float = math.inf) -> ReferenceResult:
    """Simulate the plant with exact stiction under zero-order-hold torques.

    Each communication step [k dt, (k+1) dt) holds ``torque_fn(k * dt)``. Inside it the
    hybrid system is integrated with DOP853 (rtol 1e-10, atol 1e-12) mode by mode, with
    terminal events at a sliding joint's velocity reaching 0 and a stuck joint's holding
    torque reaching +-fc; the mode is re-decided at every event, every communication
    point and at ``t_perturb``.

    Parameters
    ----------
    torque_fn : callable
        ``torque_fn(t) -> (tau1, tau2)``, called once per communication point.
    t_end, dt : float
        Length of the run and communication step; ``t_end`` must be a multiple of ``dt``.
    q0, qd0 : sequence of float
        Initial angles and velocities.
    params : PlantParameters, mapping or None
        Coefficients (see :func:`coefficients`); their FP and t_perturb are not used.
    fp, t_perturb : float
        Inertia factor, acting for t >= t_perturb (FP = 1 before).

    Returns
    -------
    ReferenceResult
    """
    plant = Plant(coefficients(params))
    n = _grid(t_end, dt)
    t_grid = np.arange(n + 1) * dt
    states = np.empty((n + 1, 4))
    modes = np.empty((n + 1, 2), dtype=int)
    y = np.array([q0[0], q0[1], qd0[0], qd0[1]], dtype=float)
    states[0] = y
    # A joint that starts at rest counts as stuck, so that leaving rest at t = 0 is a slip.
    mode = tuple(int(np.sign(v)) for v in qd0)
    log = []
    for k in range(n):
        t0, t1 = k * dt, (k + 1) * dt
        tau = tuple(float(v) for v in torque_fn(t0))
        for i, (ta, tb) in enumerate(_pieces(t0, t1, t_perturb)):
            y, mode, first = _integrate_mode_segments(plant, ta, tb, y, tau,
                                                      fp if ta >= t_perturb else 1.0, mode, log)
            if i == 0:
                modes[k] = first
        states[k + 1] = y
    modes[n] = mode
    return ReferenceResult(t_grid, states, modes, tuple(log))


def simulate_reference(torque_fn: TorqueFn, t_end: float, dt: float, q0, qd0=(0.0, 0.0),
                       params=None, fp: float = 1.0, t_perturb: float = math.inf):
    """Return ``(t, states)`` of :func:`simulate_reference_full` (same parameters).

    Returns
    -------
    t : ndarray, shape (N,)
    states : ndarray, shape (N, 4)
        ``(q1, q2, qd1, qd2)`` at every communication point.
    """
    res = simulate_reference_full(torque_fn, t_end, dt, q0, qd0, params, fp, t_perturb)
    return res.t, res.states


def holding_torques(states: np.ndarray, modes: np.ndarray, t: np.ndarray, torque_fn: TorqueFn,
                    params=None, fp: float = 1.0, t_perturb: float = math.inf) -> np.ndarray:
    """Return the friction torque each joint needs at each point, given its mode.

    For a stuck joint this is the holding torque (which must be within +-fc); for a
    sliding one it is fc times the sign of the mode.

    Returns
    -------
    ndarray, shape (N, 2)
    """
    plant = Plant(coefficients(params))
    out = np.empty((len(t), 2))
    for k, (tk, y, m) in enumerate(zip(t, states, modes)):
        tau = torque_fn(float(tk))
        f = fp if tk >= t_perturb else 1.0
        out[k] = plant.accel(y[1], y[2], y[3], tau[0], tau[1], f, int(m[0]), int(m[1]))[2:]
    return out


def simulate_smooth(torque_fn: TorqueFn, t_end: float, dt: float, q0, qd0=(0.0, 0.0), params=None,
                    fp: float = 1.0, t_perturb: float = math.inf, friction: str = "none",
                    eps: float | None = None):
    """Simulate the plant with smooth (or no) Coulomb friction, for sanity checks.

    Parameters
    ----------
    friction : {"none", "tanh"}
        "none" drops f(qd); "tanh" uses fc tanh(qd / eps).
    eps : float, optional
        Width of the tanh; defaults to the parameter ``friction_eps``.
    Other parameters as :func:`simulate_reference_full`.

    Returns
    -------
    t : ndarray, shape (N,)
    states : ndarray, shape (N, 4)
    """
    c = coefficients(params)
    plant = Plant({**c, "fc1": 0.0, "fc2": 0.0})
    if friction not in ("none", "tanh"):
        raise ValueError(f"friction must be 'none' or 'tanh', not {friction!r}")
    width = c["friction_eps"] if eps is None else eps
    if friction == "tanh" and not width > 0.0:
        raise ValueError("tanh friction needs eps > 0")
    fc1, fc2 = (c["fc1"], c["fc2"]) if friction == "tanh" else (0.0, 0.0)

    def rhs(t, y, tau1, tau2, fpv):
        _, q2, qd1, qd2 = y.tolist()
        t1 = tau1 - fc1 * math.tanh(qd1 / width) if fc1 else tau1
        t2 = tau2 - fc2 * math.tanh(qd2 / width) if fc2 else tau2
        a1, a2, _, _ = plant.accel(q2, qd1, qd2, t1, t2, fpv, 1, 1)
        return [qd1, qd2, a1, a2]

    n = _grid(t_end, dt)
    states = np.empty((n + 1, 4))
    y = np.array([q0[0], q0[1], qd0[0], qd0[1]], dtype=float)
    states[0] = y
    for k in range(n):
        t0, t1 = k * dt, (k + 1) * dt
        tau = tuple(float(v) for v in torque_fn(t0))
        for ta, tb in _pieces(t0, t1, t_perturb):
            sol = solve_ivp(rhs, (ta, tb), y, method="DOP853", rtol=RTOL, atol=ATOL,
                            args=(tau[0], tau[1], fp if ta >= t_perturb else 1.0))
            y = sol.y[:, -1].copy()
        states[k + 1] = y
    return np.arange(n + 1) * dt, states


def simulate_naive_rk4(torque_fn: TorqueFn, t_end: float, dt: float, h: float, q0,
                       qd0=(0.0, 0.0), params=None, fp: float = 1.0, t_perturb: float = math.inf):
    """Integrate with fixed-step RK4 and f = fc sign(qd), sign(0) = 0: the naive scheme.

    It chatters around zero velocity instead of sticking; it is here to show that its
    error shrinks only linearly with ``h`` (docs/model.md).

    Parameters
    ----------
    h : float
        Internal step; ``dt`` must be a whole multiple of it.
    Other parameters as :func:`simulate_reference_full`.

    Returns
    -------
    t : ndarray, shape (N,)
    states : ndarray, shape (N, 4)
    """
    c = coefficients(params)
    fc1, fc2 = c["fc1"], c["fc2"]
    plant = Plant({**c, "fc1": 0.0, "fc2": 0.0})  # friction is added here, sign(0) = 0
    sub = int(round(dt / h))
    if abs(sub * h - dt) > 1e-12 * dt:
        raise ValueError("dt must be a whole multiple of h")

    def sgn(v):
        return (v > 0.0) - (v < 0.0)

    def f(y, tau, fpv):
        _, q2, qd1, qd2 = y
        a1, a2, _, _ = plant.accel(q2, qd1, qd2, tau[0] - fc1 * sgn(qd1), tau[1] - fc2 * sgn(qd2),
                                   fpv, 1, 1)
        return (qd1, qd2, a1, a2)

    n = _grid(t_end, dt)
    states = np.empty((n + 1, 4))
    y = (float(q0[0]), float(q0[1]), float(qd0[0]), float(qd0[1]))
    states[0] = y
    for k in range(n):
        tau = tuple(float(v) for v in torque_fn(k * dt))
        for j in range(sub):
            ts = k * dt + j * h
            fpv = fp if ts >= t_perturb else 1.0
            k1 = f(y, tau, fpv)
            k2 = f(tuple(a + 0.5 * h * b for a, b in zip(y, k1)), tau, fpv)
            k3 = f(tuple(a + 0.5 * h * b for a, b in zip(y, k2)), tau, fpv)
            k4 = f(tuple(a + h * b for a, b in zip(y, k3)), tau, fpv)
            y = tuple(a + h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
                      for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4))
        states[k + 1] = y
    return np.arange(n + 1) * dt, states
