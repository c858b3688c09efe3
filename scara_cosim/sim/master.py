"""Fixed-step co-simulation master: zero-order hold between a controller (Python or an FMU) and the plant FMU."""

from __future__ import annotations

import functools
import math
import sysconfig
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from scara_cosim.control import Controller
from scara_cosim.fmi import Plant, PlantError
from scara_cosim.fmi.coupling import Coupling
from scara_cosim.model import FlowerTrajectory, PlantParameters, ReferenceTable, nominal_parameters

from .metrics import tracking_metrics
from .run_result import RunResult, Snapshot
from .signal_log import SignalLog
from .steppers import STEPPERS, choose_stepper

__all__ = ["DEFAULT_DT", "DEFAULT_DIVERGENCE_BOUND", "Master", "simulate", "step_count"]

DEFAULT_DT = 1e-3
#: Tracking-error norm (m) beyond which a run counts as lost. The flower's points are
#: within 0.6 m of the base and the arm reaches 0.8 m, so 1 m means far off the task.
DEFAULT_DIVERGENCE_BOUND = 1.0
_CHUNK = 4096  # steps between progress reports; the inner loop stays check-free


def raise_site(exc: BaseException) -> str:
    """Where ``exc`` was raised in code that is not this package's, as
    ``"my_ctrl.py:12 in torque"``: the innermost frame outside scara_cosim, the Python
    library and installed packages (a user's controller), else the innermost frame."""
    frames = traceback.extract_tb(exc.__traceback__)
    if not frames:
        return ""
    ours = Path(__file__).resolve().parents[1]
    theirs = {Path(sysconfig.get_path(k)).resolve() for k in ("stdlib", "purelib", "platlib")}

    def foreign(frame) -> bool:
        path = Path(frame.filename).resolve()
        return not any(path.is_relative_to(p) for p in (ours, *theirs))

    frame = next((f for f in reversed(frames) if foreign(f)), frames[-1])
    return f"{Path(frame.filename).name}:{frame.lineno} in {frame.name}"


def step_count(t_end: float, dt: float) -> int:
    """Number of communication steps of a run, ``round(t_end / dt)``; ValueError (naming
    the value) if dt <= 0, t_end < dt, or either is not finite."""
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt={dt!r} must be finite and > 0")
    if not (math.isfinite(t_end) and t_end >= dt):
        raise ValueError(f"t_end={t_end!r} must be finite and >= dt={dt!r}")
    return int(round(t_end / dt))


class Master:
    """Drives one controller and one plant over a fixed grid t_k = k dt.

    Per step: read y_k (q, qd, x, y), ``tau_k = controller.torque(t_k, xc, y_k, r_k)``,
    set tau_k, ``doStep(t_k, dt)``, then ``xc += dt * state_derivative(...)`` (forward
    Euler). The step path makes exactly one GetReal of 6, one SetReal of 2 and one DoStep
    (the plant's :meth:`~scara_cosim.fmi.co_simulation.Plant.step_calls`), and allocates
    no arrays, lists or dicts: outputs and torques are copied from the plant's buffers
    into rows of preallocated logs.

    Parameters
    ----------
    controller : Controller
    t_end, dt : float
        Length of the run and communication step, in s.
    plant : Plant, optional
        An instance to reuse (it is re-initialised by :meth:`start`); a new one otherwise.
    reference, params : ReferenceTable, PlantParameters, optional
        Precomputed reference on ``k dt``, k = 0..n; else the paper's flower, in the
        kinematics of ``params`` (nominal when omitted).
    divergence_bound : float
        Tracking-error norm (m) above which the run is declared diverged.
    params : PlantParameters, optional
        Kinematics for the reference; nominal when omitted.
    stepper : str
        The step engine, one of :data:`~scara_cosim.sim.steppers.STEPPERS`, chosen once
        here (:func:`~scara_cosim.sim.steppers.choose_stepper`). "compiled" refuses a
        Python controller without a compiled law, and one with a delayed coupling
        (ValueError); a controller FMU has a compiled loop of its own. :attr:`stepper`
        says which made the steps ("python" or "compiled").
    coupling : Coupling or str, optional
        A :class:`~scara_cosim.fmi.coupling.Coupling` or a word of
        :data:`~scara_cosim.fmi.coupling.COUPLINGS` ("direct", "delayed"); by default the
        controller's own: direct for a Python controller or a controller FMU with direct
        feedthrough, delayed for one without. "direct" refuses a controller FMU without
        feedthrough (ValueError). :attr:`coupling` says which applies.

    See Also
    --------
    simulate : the same run in one call.

    Examples
    --------
    >>> from scara_cosim.control import make_controller
    >>> master = Master(make_controller("pd"), 0.2)
    >>> master.start(); master.run_until(), master.result().status; master.free()
    (True, 'ok')
    """

    def __init__(self, controller: Controller, t_end: float, dt: float = DEFAULT_DT, *,
                 plant: Plant | None = None, reference: ReferenceTable | None = None,
                 divergence_bound: float = DEFAULT_DIVERGENCE_BOUND,
                 params: PlantParameters | None = None, stepper: str = "auto",
                 coupling: Coupling | str | None = None) -> None:
        if stepper not in STEPPERS:
            raise ValueError(f"stepper={stepper!r} is not one of {', '.join(STEPPERS)}")
        coupling = None if coupling is None else Coupling.parse(coupling)
        self.controller = controller
        self.n = step_count(t_end, dt)
        self.t_end, self.dt = float(t_end), float(dt)
        if not divergence_bound > 0.0:
            raise ValueError(f"divergence_bound={divergence_bound!r} must be > 0")
        self.divergence_bound = float(divergence_bound)
        params = nominal_parameters() if params is None else params
        t_grid = np.arange(self.n + 1) * self.dt
        if reference is None:
            reference = FlowerTrajectory().joint_references(t_grid, params)
        if len(reference) < self.n + 1:
            raise ValueError(f"reference has {len(reference)} rows, the run needs {self.n + 1}")
        self.reference = reference
        self.t_grid = t_grid
        self._own_plant = plant is None
        self.plant = Plant() if plant is None else plant
        self._out = np.zeros((self.n + 1, 6))
        self._tau = np.zeros((self.n + 1, 2))
        self._xc = [float(v) for v in controller.initial_state()]
        self._k = 0
        self._fail: tuple[float, str, int, str] | None = None  # t, reason, logged, status
        self._raised: tuple[str, str] | None = None  # where the controller raised, its trace
        self.fp, self.t_perturb = 1.0, 0.0
        self._snapshots: list[Snapshot] = []
        self._held = [0.0, 0.0]  # the torque a one-step delay applies next (either loop's)
        self._engine = choose_stepper(self, stepper, coupling)
        self.stepper, self.coupling = self._engine.name, self._engine.coupling

    @functools.cached_property
    def _table(self) -> np.ndarray:
        """The reference as one C-contiguous array, as the compiled loops read it."""
        return np.ascontiguousarray(self.reference.rows, dtype=float)

    @functools.cached_property
    def _rows(self) -> list[list[float]]:
        """The reference as Python floats (numpy scalars slow a law down several times)."""
        return self.reference.rows_as_lists()

    def start(self, q0: Sequence[float] = (0.0, 0.0), qd0: Sequence[float] = (0.0, 0.0),
              fp: float = 1.0, t_perturb: float = 0.0,
              overrides: Mapping[str, float] | None = None) -> None:
        """Initialise the plant at t = 0 (default: at rest at q = (0, 0)) and the controller."""
        self.plant.initialize(q0=q0, qd0=qd0, fp=fp, t_perturb=t_perturb, start_time=0.0,
                              overrides=overrides)
        self.fp, self.t_perturb = float(fp), float(t_perturb)
        self._xc = [float(v) for v in self.controller.initial_state()]
        self._k, self._fail, self._raised = 0, None, None
        self._held[:] = (0.0, 0.0)
        reason = self._engine.start()
        if reason:  # this run ends here; a batch goes on with the next
            self._fail = (0.0, reason, 0, "error")

    @property
    def can_snapshot(self) -> bool:
        """Whether :meth:`snapshot` captures the controller too (a controller FMU may not
        get and set its state)."""
        return self._engine.can_snapshot

    def snapshot(self) -> Snapshot:
        """Capture plant, controller and log at the current point (see :meth:`restore`)."""
        k = self._k
        snap = Snapshot(k=k, fmu_state=self.plant.get_state(), xc=tuple(self._xc),
                        outputs=self._out[:k].copy(), torque=self._tau[:k].copy(),
                        held=tuple(self._held), controller_state=self._engine.snapshot())
        self._snapshots.append(snap)
        return snap

    def restore(self, snap: Snapshot, fp: float | None = None,
                t_perturb: float | None = None, divergence_bound: float | None = None) -> None:
        """Go back to ``snap``; optionally change FP, t_perturb and the error bound.

        A tighter ``divergence_bound`` lets a search stop a candidate as soon as it fails.
        """
        self.plant.set_state(snap.fmu_state)
        if divergence_bound is not None:
            if not divergence_bound > 0.0:
                raise ValueError(f"divergence_bound={divergence_bound!r} must be > 0")
            self.divergence_bound = float(divergence_bound)
        self._out[:snap.k] = snap.outputs
        self._tau[:snap.k] = snap.torque
        self._xc = list(snap.xc)
        self._k, self._fail, self._raised = snap.k, None, None
        self._held[:] = snap.held
        self._engine.restore(snap.controller_state)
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
            self._engine.free_state(snap.controller_state)
        self._snapshots.clear()
        self._engine.close()
        if self._own_plant:
            self.plant.close()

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
            self._k = self._engine.steps(self, self._k, min(k_stop, self._k + _CHUNK))
            if progress is not None:
                progress(self._k, self.n)
        if self._fail is None and self._k == self.n:
            self._final_sample()
        return self._fail is None

    def _fail_at(self, k: int, reason: str, n_logged: int, fmu: bool = False,
                 status: str = "diverged") -> None:
        t_fail = k * self.dt
        if fmu:
            try:
                t_fail = self.plant.last_successful_time()
            except PlantError:
                pass
            message = self.plant.last_message()
            reason = f"{reason}: {message}" if message else reason
        self._fail = (t_fail, reason, n_logged, status)

    def _controller_raised(self, k: int, exc: Exception) -> int:
        """The run ends at step k (returned) as "error", the exception's first line its
        reason."""
        text = (str(exc).strip().splitlines() or [""])[0]
        self._fail_at(k, f"the controller raised {type(exc).__name__}"
                      + (f": {text}" if text else ""), k, status="error")
        # made here, where the traceback is: a worker's result is pickled without it
        self._raised = raise_site(exc), "".join(traceback.format_exception(exc))
        return k

    def _output_problem(self) -> str:
        values = list(self.plant.outputs)
        if not all(math.isfinite(v) for v in values):
            return f"non-finite plant outputs {values}"
        return f"tracking error above the bound {self.divergence_bound} m"

    def _final_sample(self) -> None:
        # Log y_n and the torque the controller would hold next, for complete signals.
        n = self.n
        self.plant.step_calls().read_outputs()
        y = list(self.plant.outputs)
        self._out[n] = y
        if not all(math.isfinite(v) for v in y):
            self._fail_at(n, f"non-finite plant outputs {y}", n)
            return
        r = self.reference.rows[n].tolist()
        tau = self._engine.final_torque(self, n, y, r)
        if tau is None:  # the controller raised: the run failed at n
            return
        self._tau[n] = tau if all(math.isfinite(v) for v in tau) else self._tau[n - 1]

    def result(self, wall_time: float = 0.0) -> RunResult:
        """The run's outcome so far, with the log truncated at a failure."""
        if self._fail is None:
            n_logged = self._k + 1 if self._k == self.n else self._k
            status, t_fail, reason = "ok", None, ""
        else:
            t_fail, reason, n_logged, status = self._fail
        n_logged = max(0, min(n_logged, self.n + 1))
        log = SignalLog.from_arrays(self.t_grid[:n_logged], self.reference.rows[:n_logged],
                                    self._out[:n_logged].copy(), self._tau[:n_logged].copy(),
                                    *self._engine.logged(n_logged))
        metrics = None
        if n_logged >= 2:
            metrics = tracking_metrics(log.t, log.ex, log.ey, log.torque)
        raised_at, trace = self._raised if self._fail is not None and self._raised else ("", "")
        return RunResult(controller=self.controller.name, t_end=self.t_end, dt=self.dt,
                         status=status, t_fail=t_fail, reason=reason, log=log,
                         metrics=metrics, fp=self.fp, t_perturb=self.t_perturb,
                         wall_time=wall_time, stepper=self.stepper, coupling=self.coupling,
                         raised_at=raised_at, trace=trace)


def simulate(controller: Controller, t_end: float, dt: float = DEFAULT_DT, *,
             fp: float = 1.0, t_perturb: float = 0.0, q0: Sequence[float] = (0.0, 0.0),
             divergence_bound: float = DEFAULT_DIVERGENCE_BOUND, plant: Plant | None = None,
             reference: ReferenceTable | None = None,
             overrides: Mapping[str, float] | None = None,
             progress: Callable[[int, int], None] | None = None,
             stepper: str = "auto", coupling: Coupling | str | None = None) -> RunResult:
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
    divergence_bound : float
        Tracking-error norm (m) that counts as divergence.
    plant : Plant, optional
        Instance to reuse; it is left open.
    reference : ReferenceTable, optional
        Precomputed reference for the grid.
    overrides : mapping, optional
        Other plant parameter start values.
    progress : callable, optional
        ``progress(k, n)`` called every few thousand steps.
    stepper : str
        The step engine, one of :data:`~scara_cosim.sim.steppers.STEPPERS`; the result's
        ``stepper`` says which ran.
    coupling : Coupling or str, optional
        "direct" or "delayed" (or a :class:`~scara_cosim.fmi.coupling.Coupling`;
        :class:`Master`); the result's ``coupling`` says which applied.

    Returns
    -------
    RunResult

    See Also
    --------
    Master : the same run step by step (its example).
    scara_cosim.study.run_tasks : many runs at once, on the engine.

    Examples
    --------
    >>> from scara_cosim.control import make_controller
    >>> simulate(make_controller("pd"), 0.5).status
    'ok'
    """
    wall = time.perf_counter()
    master = Master(controller, t_end, dt, plant=plant, reference=reference,
                    divergence_bound=divergence_bound, stepper=stepper, coupling=coupling)
    try:
        master.start(q0=q0, fp=fp, t_perturb=t_perturb, overrides=overrides)
        master.run_until(progress=progress)
        return master.result(wall_time=time.perf_counter() - wall)
    finally:
        master.free()
