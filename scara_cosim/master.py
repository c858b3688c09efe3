"""Fixed-step co-simulation master: zero-order hold between a Python controller and the plant FMU."""

from __future__ import annotations

import ctypes
import dataclasses
import math
import time
from collections.abc import Callable, Mapping, Sequence

import numpy as np
from fmpy.fmi1 import FMICallException

from .controllers import Controller
from .metrics import TrackingMetrics, tracking_metrics
from .parameters import PlantParameters, nominal_parameters
from .plant import FMI_WARNING, Plant
from .signal_log import SignalLog
from .trajectory import XD, YD, FlowerTrajectory, ReferenceTable

__all__ = [
    "DEFAULT_DT",
    "DEFAULT_ERROR_BOUND",
    "RunResult",
    "Snapshot",
    "Master",
    "simulate",
    "step_count",
]

DEFAULT_DT = 1e-3
#: Tracking-error norm (m) beyond which a run counts as lost. The flower's points are
#: within 0.6 m of the base and the arm reaches 0.8 m, so 1 m means far off the task.
DEFAULT_ERROR_BOUND = 1.0
_CHUNK = 4096  # steps between progress reports; the inner loop stays check-free
_OUT_BYTES = 6 * ctypes.sizeof(ctypes.c_double)
_TAU_BYTES = 2 * ctypes.sizeof(ctypes.c_double)


def step_count(t_end: float, dt: float) -> int:
    """Number of communication steps of a run, ``round(t_end / dt)``.

    Raises
    ------
    ValueError
        If dt <= 0, t_end < dt, or either is not finite; the message names the value.
    """
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt={dt!r} must be finite and > 0")
    if not (math.isfinite(t_end) and t_end >= dt):
        raise ValueError(f"t_end={t_end!r} must be finite and >= dt={dt!r}")
    return int(round(t_end / dt))


@dataclasses.dataclass(frozen=True)
class RunResult:
    """Outcome of one run.

    Attributes
    ----------
    controller : str
        Registry name of the controller.
    t_end, dt : float
        Requested length and communication step, in s.
    status : str
        "ok" or "diverged".
    t_fail : float or None
        Time the run failed (the FMU's last successful time for a failed step).
    reason : str
        Why it failed, "" when ok.
    log : SignalLog
        Signals up to the last complete sample.
    metrics : TrackingMetrics or None
        Indexes of the logged part; None when fewer than 2 samples were logged.
    fp, t_perturb : float
        Plant perturbation of the run.
    wall_time : float
        Seconds the run took.
    """

    controller: str
    t_end: float
    dt: float
    status: str
    t_fail: float | None
    reason: str
    log: SignalLog
    metrics: TrackingMetrics | None
    fp: float = 1.0
    t_perturb: float = 0.0
    wall_time: float = 0.0

    @property
    def ok(self) -> bool:
        """True when the run completed."""
        return self.status == "ok"

    def to_dict(self) -> dict:
        """Run-result mapping (docs/result-files.md): controller, t_end, dt, status, ise, ..."""
        out = {"controller": self.controller, "t_end": self.t_end, "dt": self.dt,
               "status": self.status, "fp": self.fp, "t_perturb": self.t_perturb}
        if self.t_fail is not None:
            out["t_fail"] = self.t_fail
            out["reason"] = self.reason
        if self.metrics is not None:
            out.update(self.metrics.to_dict())
        else:
            out["ise"] = {"x": None, "y": None}
            out["itse"] = {"x": None, "y": None}
        out["wall_time"] = self.wall_time
        return out


@dataclasses.dataclass(frozen=True)
class Snapshot:
    """State of a :class:`Master` at communication point k (steps 0..k-1 done).

    Attributes
    ----------
    k : int
        Index of the next sample to read.
    fmu_state : object
        The plant's FMU state (owned by the plant; freed by :meth:`Master.free`).
    xc : tuple of float
        Controller state.
    outputs, torque : ndarray
        Copies of the log rows 0..k-1.
    """

    k: int
    fmu_state: object
    xc: tuple[float, ...]
    outputs: np.ndarray
    torque: np.ndarray


class Master:
    """Drives one controller and one plant over a fixed grid t_k = k dt.

    Per step: read y_k (q, qd, x, y), ``tau_k = controller.torque(t_k, xc, y_k, r_k)``,
    set tau_k, ``doStep(t_k, dt)``, then ``xc += dt * state_derivative(...)`` (forward
    Euler). The step path makes exactly one GetReal of 6, one SetReal of 2 and one DoStep,
    and allocates no arrays, lists or dicts: outputs and torques are copied with memmove
    from the FMU buffers into preallocated logs.

    Parameters
    ----------
    controller : Controller
        The control law.
    t_end : float
        Length of the run in s.
    dt : float
        Communication step in s.
    plant : Plant, optional
        An instance to reuse (it is re-initialised by :meth:`start`); a new one otherwise.
    reference : ReferenceTable, optional
        Precomputed reference on ``k dt``, k = 0..n; the paper's flower otherwise.
    error_bound : float
        Tracking-error norm (m) above which the run is declared diverged.
    params : PlantParameters, optional
        Kinematics for the reference; nominal when omitted.
    """

    def __init__(self, controller: Controller, t_end: float, dt: float = DEFAULT_DT, *,
                 plant: Plant | None = None, reference: ReferenceTable | None = None,
                 error_bound: float = DEFAULT_ERROR_BOUND,
                 params: PlantParameters | None = None) -> None:
        self.controller = controller
        self.n = step_count(t_end, dt)
        self.t_end, self.dt = float(t_end), float(dt)
        if not error_bound > 0.0:
            raise ValueError(f"error_bound={error_bound!r} must be > 0")
        self.error_bound = float(error_bound)
        params = nominal_parameters() if params is None else params
        t_grid = np.arange(self.n + 1) * self.dt
        if reference is None:
            reference = FlowerTrajectory().joint_references(t_grid, params)
        if len(reference) < self.n + 1:
            raise ValueError(f"reference has {len(reference)} rows, the run needs {self.n + 1}")
        self.reference = reference
        self.t_grid = t_grid
        # Python floats: numpy scalars would make each control law several times slower.
        self._rows = reference.rows_as_lists()
        self._own_plant = plant is None
        self.plant = Plant() if plant is None else plant
        self._out = np.zeros((self.n + 1, 6))
        self._tau = np.zeros((self.n + 1, 2))
        self._xc = [float(v) for v in controller.initial_state()]
        self._k = 0
        self._fail: tuple[float, str, int] | None = None
        self.fp, self.t_perturb = 1.0, 0.0
        self._snapshots: list[Snapshot] = []

    # -- set-up -----------------------------------------------------------------------

    def start(self, q0: Sequence[float] = (0.0, 0.0), qd0: Sequence[float] = (0.0, 0.0),
              fp: float = 1.0, t_perturb: float = 0.0,
              overrides: Mapping[str, float] | None = None) -> None:
        """Initialise the plant at t = 0 (default: at rest at q = (0, 0)) and the controller."""
        self.plant.initialize(q0=q0, qd0=qd0, fp=fp, t_perturb=t_perturb, start_time=0.0,
                              overrides=overrides)
        self.fp, self.t_perturb = float(fp), float(t_perturb)
        self._xc = [float(v) for v in self.controller.initial_state()]
        self._k, self._fail = 0, None

    def snapshot(self) -> Snapshot:
        """Capture plant, controller and log at the current point (see :meth:`restore`)."""
        k = self._k
        snap = Snapshot(k=k, fmu_state=self.plant.get_state(), xc=tuple(self._xc),
                        outputs=self._out[:k].copy(), torque=self._tau[:k].copy())
        self._snapshots.append(snap)
        return snap

    def restore(self, snap: Snapshot, fp: float | None = None,
                t_perturb: float | None = None, error_bound: float | None = None) -> None:
        """Go back to ``snap``; optionally change FP, t_perturb and the error bound.

        A tighter ``error_bound`` lets a search stop a candidate as soon as it fails.
        """
        self.plant.set_state(snap.fmu_state)
        if error_bound is not None:
            if not error_bound > 0.0:
                raise ValueError(f"error_bound={error_bound!r} must be > 0")
            self.error_bound = float(error_bound)
        self._out[:snap.k] = snap.outputs
        self._tau[:snap.k] = snap.torque
        self._xc = list(snap.xc)
        self._k, self._fail = snap.k, None
        changes = {}
        if fp is not None:
            changes["FP"] = self.fp = float(fp)
        if t_perturb is not None:
            changes["t_perturb"] = self.t_perturb = float(t_perturb)
        if changes:
            self.plant.set_values(changes)

    def free(self) -> None:
        """Release snapshots, and the plant when this master created it."""
        for snap in self._snapshots:
            self.plant.free_state(snap.fmu_state)
        self._snapshots.clear()
        if self._own_plant:
            self.plant.close()

    # -- running ----------------------------------------------------------------------

    def run_until(self, t_stop: float | None = None,
                  progress: Callable[[int, int], None] | None = None) -> bool:
        """Advance to ``t_stop`` (default t_end), or until the run fails.

        Returns
        -------
        bool
            True when the run has not failed.
        """
        k_stop = self.n if t_stop is None else min(self.n, int(round(t_stop / self.dt)))
        while self._fail is None and self._k < k_stop:
            k1 = min(k_stop, self._k + _CHUNK)
            try:
                self._k = self._steps(self._k, k1)
            except FMICallException as exc:
                self._fail_at(self._k, f"FMI call failed: {exc}", self._k + 1, fmu=True)
            if progress is not None:
                progress(self._k, self.n)
        if self._fail is None and self._k == self.n:
            self._final_sample()
        return self._fail is None

    def _fail_at(self, k: int, reason: str, n_logged: int, fmu: bool = False) -> None:
        t_fail = k * self.dt
        if fmu:
            try:
                t_fail = self.plant.last_successful_time()
            except FMICallException:
                pass
            message = self.plant.last_message()
            reason = f"{reason}: {message}" if message else reason
        self._fail = (t_fail, reason, n_logged)

    def _steps(self, k0: int, k1: int) -> int:
        """The per-step loop over [k0, k1); returns the next k (k1 unless it failed)."""
        plant, comp, dt = self.plant, self.plant.component, self.dt
        set_real, do_step, get_real = plant.set_real, plant.do_step, plant.get_real
        vr_in, vr_out, buf_in, buf_out = plant.vr_in, plant.vr_out, plant.buf_in, plant.buf_out
        in_addr, out_addr = ctypes.addressof(buf_in), ctypes.addressof(buf_out)
        out_base, tau_base = self._out.ctypes.data, self._tau.ctypes.data
        memmove, isfinite = ctypes.memmove, math.isfinite
        torque, derivative = self.controller.torque, self.controller.state_derivative
        rows, xc, bound2 = self._rows, self._xc, self.error_bound ** 2
        two_states = len(xc) == 2
        for k in range(k0, k1):
            t = k * dt
            if get_real(comp, vr_out, 6, buf_out) > FMI_WARNING:
                self._fail_at(k, f"{plant.fmi_names['get']} failed", k, fmu=True)
                return k
            memmove(out_base + k * _OUT_BYTES, out_addr, _OUT_BYTES)
            r = rows[k]
            ex, ey = r[XD] - buf_out[4], r[YD] - buf_out[5]
            if not ex * ex + ey * ey <= bound2:  # also catches NaN outputs
                self._fail_at(k, self._output_problem(), k)
                return k
            tau1, tau2 = torque(t, xc, buf_out, r)
            if not (isfinite(tau1) and isfinite(tau2)):
                self._fail_at(k, f"non-finite controller torque ({tau1!r}, {tau2!r}); "
                              "not sent to the FMU", k)
                return k
            buf_in[0] = tau1
            buf_in[1] = tau2
            memmove(tau_base + k * _TAU_BYTES, in_addr, _TAU_BYTES)
            if set_real(comp, vr_in, 2, buf_in) > FMI_WARNING:
                self._fail_at(k, f"{plant.fmi_names['set']} of the torques failed", k,
                              fmu=True)
                return k
            if two_states:
                d0, d1 = derivative(t, xc, buf_out, r)
                xc[0] += dt * d0
                xc[1] += dt * d1
            elif xc:
                for i, d in enumerate(derivative(t, xc, buf_out, r)):
                    xc[i] += dt * d
            # noSetFMUStatePriorToCurrentPoint = false: the FP search restores snapshots
            if do_step(comp, t, dt, 0) > FMI_WARNING:
                self._fail_at(k, f"{plant.fmi_names['step']} failed", k + 1, fmu=True)
                return k + 1
        return k1

    def _output_problem(self) -> str:
        values = list(self.plant.buf_out)
        if not all(math.isfinite(v) for v in values):
            return f"non-finite plant outputs {values}"
        return f"tracking error above the bound {self.error_bound} m"

    def _final_sample(self) -> None:
        # Log y_n and the torque the controller would hold next, for complete signals.
        n, plant = self.n, self.plant
        plant.get_real(plant.component, plant.vr_out, 6, plant.buf_out)
        y = list(plant.buf_out)
        self._out[n] = y
        if not all(math.isfinite(v) for v in y):
            self._fail_at(n, f"non-finite plant outputs {y}", n)
            return
        tau = self.controller.torque(n * self.dt, self._xc, y, self._rows[n])
        self._tau[n] = tau if all(math.isfinite(v) for v in tau) else self._tau[n - 1]

    def result(self, wall_time: float = 0.0) -> RunResult:
        """The run's outcome so far, with the log truncated at a failure."""
        if self._fail is None:
            n_logged = self._k + 1 if self._k == self.n else self._k
            status, t_fail, reason = "ok", None, ""
        else:
            t_fail, reason, n_logged = self._fail
            status = "diverged"
        n_logged = max(0, min(n_logged, self.n + 1))
        log = SignalLog.from_arrays(self.t_grid[:n_logged], self.reference.rows[:n_logged],
                                    self._out[:n_logged].copy(), self._tau[:n_logged].copy())
        metrics = None
        if n_logged >= 2:
            metrics = tracking_metrics(log.t, log.ex, log.ey, log.torque)
        return RunResult(controller=self.controller.name, t_end=self.t_end, dt=self.dt,
                         status=status, t_fail=t_fail, reason=reason, log=log,
                         metrics=metrics, fp=self.fp, t_perturb=self.t_perturb,
                         wall_time=wall_time)


def simulate(controller: Controller, t_end: float, dt: float = DEFAULT_DT, *,
             fp: float = 1.0, t_perturb: float = 0.0, q0: Sequence[float] = (0.0, 0.0),
             error_bound: float = DEFAULT_ERROR_BOUND, plant: Plant | None = None,
             reference: ReferenceTable | None = None,
             overrides: Mapping[str, float] | None = None,
             progress: Callable[[int, int], None] | None = None) -> RunResult:
    """Run one closed loop from rest at ``q0`` over [0, t_end]; never raises on divergence.

    Parameters
    ----------
    controller : Controller
    t_end, dt : float
        Length and communication step in s.
    fp, t_perturb : float
        Plant inertia factor and the time it starts acting.
    q0 : sequence of 2 floats
        Initial joint angles (the experiments' start, docs/experiments.md: (0, 0)).
    error_bound : float
        Tracking-error norm (m) that counts as divergence.
    plant : Plant, optional
        Instance to reuse; it is left open.
    reference : ReferenceTable, optional
        Precomputed reference for the grid.
    overrides : mapping, optional
        Other plant parameter start values.
    progress : callable, optional
        ``progress(k, n)`` called every few thousand steps.

    Returns
    -------
    RunResult
    """
    wall = time.perf_counter()
    master = Master(controller, t_end, dt, plant=plant, reference=reference,
                    error_bound=error_bound)
    try:
        master.start(q0=q0, fp=fp, t_perturb=t_perturb, overrides=overrides)
        master.run_until(progress=progress)
        return master.result(wall_time=time.perf_counter() - wall)
    finally:
        master.free()
