"""Continuous-time closed loop: the controller inside the ODE of the model-exchange FMU, switches located by the solver.

The co-simulation master holds each torque over a communication step (zero-order hold).
Here the controller is evaluated at every stage of a variable-step solver
(``scipy.integrate.solve_ivp``), as a MATLAB ``ode45`` loop with the law inside the ODE
would do, so the loop is the limit of the sampled one as dt goes to 0. The ODE state is
the plant's ``[q1, q2, qd1, qd2]``, the controller's own states (the SMCD integral of the
error), and four quadrature states for ISE_x, ISE_y, ITSE_x, ITSE_y, which are therefore
integrated to the solver's tolerance instead of summed over samples.

Stiction is the FMU's: the solver watches its event indicators (terminal events,
crossing from above), and at each root the FMU's event iteration decides the friction
modes and may set a velocity to 0. Between events the modes are fixed and the right-hand
side is smooth apart from kinks of the law itself (``s / (|s| + beta)`` at s = 0), which
the step-size control absorbs.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence

import numpy as np
from scipy.integrate import solve_ivp

from scara_cosim.control import Controller
from scara_cosim.fmi import HybridPlant, PlantEvaluationError
from scara_cosim.fmi.hybrid import N_INDICATORS
from scara_cosim.model import FlowerTrajectory, PlantParameters, nominal_parameters
from scara_cosim.model.trajectory import XD, YD

__all__ = ["ContinuousResult", "scalar_reference", "simulate_continuous"]

#: A second event this close after the previous one, in s, means the FMU kept a mode
#: that the indicator already declares ended (the root is located to within rounding):
#: the loop then integrates past it over :data:`NUDGE` s before the next event iteration.
SAME_EVENT = 1e-12
NUDGE = 1e-9


def scalar_reference(trajectory: FlowerTrajectory, params: PlantParameters
                     ) -> Callable[[float], list[float]]:
    """One reference row at a single time, in plain floats: the solver's fast path.

    Returns ``ref(t)``, a list in the column order of
    :data:`scara_cosim.trajectory.COLUMNS`, equal to a row of
    :meth:`FlowerTrajectory.joint_references` (same formulas, evaluated on floats; a test
    checks them against each other).
    """
    r0, r1, wp, wt = trajectory.r0, trajectory.r1, trajectory.w_petal, trajectory.w_turn
    cx, cy = trajectory.center
    l1, l2 = params.l1, params.l2
    cos, sin, atan2 = math.cos, math.sin, math.atan2

    def ref(t: float) -> list[float]:
        cp, sp, ct, st = cos(wp * t), sin(wp * t), cos(wt * t), sin(wt * t)
        r, dr, ddr = r0 + r1 * cp, -r1 * wp * sp, -r1 * wp * wp * cp
        x, y = r * ct + cx, r * st + cy
        vx, vy = dr * ct - r * wt * st, dr * st + r * wt * ct
        ax = ddr * ct - 2.0 * dr * wt * st - r * wt * wt * ct
        ay = ddr * st + 2.0 * dr * wt * ct - r * wt * wt * st
        c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        q2 = math.acos(min(1.0, max(-1.0, c2)))
        s2, c2 = sin(q2), cos(q2)
        q1 = atan2(y, x) - atan2(l2 * s2, l1 + l2 * c2)
        s1, c1, s12, c12 = sin(q1), cos(q1), sin(q1 + q2), cos(q1 + q2)
        j11, j12, j21, j22 = -(l1 * s1 + l2 * s12), -l2 * s12, l1 * c1 + l2 * c12, l2 * c12
        det = j11 * j22 - j12 * j21
        w1, w2 = (j22 * vx - j12 * vy) / det, (j11 * vy - j21 * vx) / det
        w12 = w1 + w2
        hx = ax + l1 * c1 * w1 * w1 + l2 * c12 * w12 * w12
        hy = ay + l1 * s1 * w1 * w1 + l2 * s12 * w12 * w12
        return [q1, q2, w1, w2, (j22 * hx - j12 * hy) / det, (j11 * hy - j21 * hx) / det,
                x, y, vx, vy, ax, ay]

    return ref


@dataclasses.dataclass(frozen=True)
class ContinuousResult:
    """Outcome of one continuous-time run.

    Attributes
    ----------
    controller : str
        Registry name of the controller.
    t_end : float
        Requested length in s.
    status : str
        "ok" or "diverged".
    t_fail : float or None
        Time the run stopped early.
    reason : str
        Why it stopped, "" when ok.
    ise, itse : tuple of 2 floats
        (x, y) indexes, integrated as ODE states up to the end (or the failure).
    events : int
        Event iterations of the FMU (friction switches located by the solver).
    nudges : int
        Events the FMU left unresolved, passed by integrating :data:`NUDGE` s further.
    rhs_calls : int
        Right-hand-side evaluations.
    t, states : ndarray
        Samples at the requested times (empty when none were asked for); ``states``
        has columns q1, q2, qd1, qd2.
    wall_time : float
        Seconds the run took.
    """

    controller: str
    t_end: float
    status: str
    t_fail: float | None
    reason: str
    ise: tuple[float, float]
    itse: tuple[float, float]
    events: int
    nudges: int
    rhs_calls: int
    t: np.ndarray
    states: np.ndarray
    wall_time: float

    @property
    def ok(self) -> bool:
        """True when the run completed."""
        return self.status == "ok"


class _Loop:
    """The closed-loop right-hand side and its event functions over one plant instance."""

    def __init__(self, controller: Controller, plant: HybridPlant, ref, params,
                 error_bound: float) -> None:
        self.ctrl, self.plant, self.ref = controller, plant, ref
        self.nc = controller.n_states
        self.l1, self.l2 = float(params.l1), float(params.l2)
        self.bound2 = error_bound * error_bound
        self.calls = 0
        self._key: tuple | None = None
        self._g = np.zeros(N_INDICATORS + 1)

    def torque(self, t: float, xs: list[float], r) -> tuple[float, float]:
        tau1, tau2 = self.ctrl.torque(t, xs[4:4 + self.nc], xs, r)
        if not (math.isfinite(tau1) and math.isfinite(tau2)):
            raise PlantEvaluationError(f"non-finite controller torque ({tau1}, {tau2}) at t={t}")
        return tau1, tau2

    def _eval(self, t: float, x: np.ndarray) -> np.ndarray:
        xs = x.tolist()
        r = self.ref(t)
        tau1, tau2 = self.torque(t, xs, r)
        dx, z = self.plant.evaluate(t, xs, tau1, tau2)
        q1, q12 = xs[0], xs[0] + xs[1]
        ex = r[XD] - (self.l1 * math.cos(q1) + self.l2 * math.cos(q12))
        ey = r[YD] - (self.l1 * math.sin(q1) + self.l2 * math.sin(q12))
        ex2, ey2 = ex * ex, ey * ey
        self._key = (t, x.tobytes())
        self._g[:N_INDICATORS] = z
        self._g[N_INDICATORS] = self.bound2 - ex2 - ey2
        out = np.empty(x.size)
        out[:4] = dx
        if self.nc:
            out[4:4 + self.nc] = self.ctrl.state_derivative(t, xs[4:4 + self.nc], xs, r)
        out[4 + self.nc:] = (ex2, ey2, t * ex2, t * ey2)
        return out

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        self.calls += 1
        return self._eval(t, x)

    def indicator(self, i: int) -> Callable[[float, np.ndarray], float]:
        def g(t: float, x: np.ndarray) -> float:
            if self._key != (t, x.tobytes()):
                self._eval(t, x)
            return float(self._g[i])
        g.terminal = True
        g.direction = -1.0
        return g

    def event(self, t: float, x: np.ndarray) -> np.ndarray:
        """The FMU's event iteration at (t, x); returns the state after it.

        The FMU decides the modes with the torques of the state just before the event (a
        law with friction compensation still pushes the way the joint was moving). Deciding
        again with the torques after a joint stopped makes the sign(qd) compensation and
        the stiction decision chase each other (a Zeno sequence of events in the SMCD run).
        """
        xs = x.tolist()
        tau1, tau2 = self.torque(t, xs, self.ref(t))
        plant_x, _ = self.plant.handle_event(t, xs, tau1, tau2)
        out = x.copy()
        out[:4] = plant_x
        self._key = None
        return out


def simulate_continuous(controller: Controller, t_end: float, *,
                        q0: Sequence[float] = (0.0, 0.0),
                        plant_params: PlantParameters | None = None,
                        fmu: str | None = None, rtol: float = 1e-9, atol: float = 1e-11,
                        method: str = "DOP853", t_eval: Sequence[float] | None = None,
                        error_bound: float = 1.0, max_events: int = 100_000,
                        trajectory: FlowerTrajectory | None = None) -> ContinuousResult:
    """Run the closed loop in continuous time over [0, t_end] from rest at ``q0``.

    Parameters
    ----------
    controller : Controller
        The law, evaluated at every solver stage.
    t_end : float
        Length in s (> 0).
    q0 : sequence of 2 floats
        Initial joint angles; the arm starts at rest.
    plant_params : PlantParameters, optional
        The plant's coefficients (FP acts from t = 0); nominal when omitted.
    fmu : str, optional
        FMU path.
    rtol, atol : float
        Solver tolerances, on every state including the quadratures.
    method : str
        An explicit ``solve_ivp`` method.
    t_eval : sequence of float, optional
        Times at which to keep the plant state.
    error_bound : float
        Tracking-error norm (m) at which the run counts as diverged.
    max_events : int
        Event iterations allowed before the run is declared a Zeno point.
    trajectory : FlowerTrajectory, optional
        The reference; the paper's flower when omitted.

    Returns
    -------
    ContinuousResult
        Never raises on divergence: a failing FMU or torque ends the run as "diverged".
    """
    if not (math.isfinite(t_end) and t_end > 0.0):
        raise ValueError(f"t_end={t_end!r} must be finite and > 0")
    wall = time.perf_counter()
    params = nominal_parameters() if plant_params is None else plant_params
    ref = scalar_reference(trajectory or FlowerTrajectory(), nominal_parameters())
    plant = HybridPlant((q0[0], q0[1], 0.0, 0.0), params, fmu)
    x0 = np.concatenate(([q0[0], q0[1], 0.0, 0.0], controller.initial_state(), np.zeros(4)))
    loop = _Loop(controller, plant, ref, params, error_bound)
    run = _Run(loop, dict(method=method, rtol=rtol, atol=atol), max_events)
    try:
        run.integrate(x0, float(t_end), np.asarray([] if t_eval is None else t_eval, float))
    except PlantEvaluationError as exc:
        run.fail(run.t, str(exc))
    finally:
        plant.close()
    q = 4 + controller.n_states
    x = run.x
    return ContinuousResult(
        controller=controller.name, t_end=float(t_end), status=run.status, t_fail=run.t_fail,
        reason=run.reason, ise=(float(x[q]), float(x[q + 1])),
        itse=(float(x[q + 2]), float(x[q + 3])), events=plant.events, nudges=run.nudges,
        rhs_calls=loop.calls,
        t=np.concatenate(run.kept_t) if run.kept_t else np.zeros(0),
        states=np.concatenate(run.kept_x) if run.kept_x else np.zeros((0, 4)),
        wall_time=time.perf_counter() - wall)


class _Run:
    """Segments between events: integrate, locate the first event, let the FMU decide."""

    def __init__(self, loop: _Loop, options: dict, max_events: int) -> None:
        self.loop, self.options, self.max_events = loop, options, max_events
        self.events = [loop.indicator(i) for i in range(N_INDICATORS + 1)]
        self.t, self.x = 0.0, np.zeros(0)
        self.status, self.reason, self.t_fail = "ok", "", None
        self.nudges, self.kept_t, self.kept_x = 0, [], []

    def fail(self, t: float, reason: str) -> None:
        self.status, self.reason, self.t_fail = "diverged", reason, t

    def integrate(self, x0: np.ndarray, t_end: float, t_eval: np.ndarray) -> None:
        bound = f"tracking error above the bound {self.loop.bound2 ** 0.5:g} m"
        self.x = x0
        self.x = self.loop.event(0.0, x0)  # settle the modes at the start
        if self.events[N_INDICATORS](0.0, self.x) < 0.0:
            return self.fail(0.0, bound)
        last_event = -math.inf
        while self.t < t_end:
            sol = self._segment(t_end, t_eval)
            if sol.status == -1:
                return self.fail(self.t, f"solver failed: {sol.message}")
            if sol.status == 0:
                self.t = t_end
                return None
            i = min((k for k in range(len(self.events)) if sol.t_events[k].size),
                    key=lambda k: sol.t_events[k][0])
            t_e, x_e = float(sol.t_events[i][0]), sol.y_events[i][0]
            self.t, self.x = t_e, x_e
            if i == N_INDICATORS:
                return self.fail(t_e, bound)
            if t_e - last_event <= SAME_EVENT * max(1.0, t_e):
                t_e, x_e = self._nudge(t_e, x_e)
            self.t, self.x, last_event = t_e, self.loop.event(t_e, x_e), t_e
            if self.loop.plant.events > self.max_events:
                return self.fail(t_e, f"more than {self.max_events} friction events: a Zeno "
                                 f"point at t={t_e}")
        return None

    def _segment(self, t_end: float, t_eval: np.ndarray):
        after = t_eval > self.t if self.kept_t else t_eval >= self.t  # a time is kept once
        span = t_eval[after & (t_eval < t_end)]
        # t_end is always asked for: with t_eval, sol.y holds only the asked-for times.
        points = np.append(span, t_end) if span.size or t_eval.size else None
        sol = solve_ivp(self.loop.rhs, (self.t, t_end), self.x, events=self.events,
                        t_eval=points, **self.options)
        t, y = np.asarray(sol.t), np.asarray(sol.y).reshape(self.x.size, -1)
        keep = np.isin(t, t_eval)
        if keep.any():
            self.kept_t.append(t[keep])
            self.kept_x.append(y[:4, keep].T)
        if y.shape[1]:
            self.x = y[:, -1]
        return sol

    def _nudge(self, t_e: float, x_e: np.ndarray) -> tuple[float, np.ndarray]:
        # The FMU kept a mode its own indicator declares ended: integrate past the root.
        self.nudges += 1
        sol = solve_ivp(self.loop.rhs, (t_e, t_e + NUDGE), x_e, method="RK45",
                        rtol=self.options["rtol"], atol=self.options["atol"])
        return t_e + NUDGE, sol.y[:, -1]
