"""Fixed-step co-simulation master: zero-order hold between a controller (Python or an FMU) and the plant FMU."""

from __future__ import annotations

import functools
import math
import sys
import time
import warnings
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from scara_cosim.control import Controller
from scara_cosim.fmi import FmiStatus, Plant, PlantError
from scara_cosim.model import (OUTPUT_NAMES, FlowerTrajectory, PlantParameters, ReferenceTable,
                               nominal_parameters)
from scara_cosim.model.trajectory import XD, YD

from .metrics import tracking_metrics
from .run_result import RunResult, Snapshot
from .signal_log import SignalLog

__all__ = ["LOOPS", "COUPLINGS", "AUTO_COMPILED_STEPS", "DEFAULT_DT", "DEFAULT_DIVERGENCE_BOUND",
           "Master", "simulate", "step_count"]

DEFAULT_DT = 1e-3
#: Tracking-error norm (m) beyond which a run counts as lost. The flower's points are
#: within 0.6 m of the base and the arm reaches 0.8 m, so 1 m means far off the task.
DEFAULT_DIVERGENCE_BOUND = 1.0
_CHUNK = 4096  # steps between progress reports; the inner loop stays check-free
#: How a run's steps are made: "python" (this module's loop), "compiled" (numba,
#: :mod:`scara_cosim.sim.compiled`) or "auto" (compiled when the controller has a compiled
#: law and loading numba pays: see :data:`AUTO_COMPILED_STEPS`).
LOOPS = ("auto", "compiled", "python")
#: Under "auto", runs of fewer steps stay in Python unless numba is loaded already: loading
#: it costs about a second, what the Python loop needs for some 10,000 steps.
AUTO_COMPILED_STEPS = 10_000
#: How the torque computed at t_k reaches the plant: "direct" (on [t_k, t_k+1), zero-order
#: hold) or "delayed" (on [t_k+1, t_k+2), as masters that exchange values after each
#: step apply it; 0 on the first step). A controller FMU without direct feedthrough is
#: delayed by its own model structure.
COUPLINGS = ("direct", "delayed")
_X, _Y = OUTPUT_NAMES.index("x"), OUTPUT_NAMES.index("y")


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
    loop : str
        One of :data:`LOOPS`. "compiled" refuses a Python controller without a compiled
        law, and one with a delayed coupling (ValueError); a controller FMU has a compiled
        loop of its own. :attr:`loop` says which loop runs.
    coupling : str, optional
        One of :data:`COUPLINGS`; by default the controller's own: direct for a Python
        controller or a controller FMU with direct feedthrough, delayed for one without.
        "direct" refuses a controller FMU without feedthrough (ValueError).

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
                 params: PlantParameters | None = None, loop: str = "auto",
                 coupling: str | None = None) -> None:
        if loop not in LOOPS:
            raise ValueError(f"loop={loop!r} is not one of {', '.join(LOOPS)}")
        if coupling is not None and coupling not in COUPLINGS:
            raise ValueError(f"coupling={coupling!r} is not one of {', '.join(COUPLINGS)}")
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
        self.fp, self.t_perturb = 1.0, 0.0
        self._snapshots: list[Snapshot] = []
        self._held = [0.0, 0.0]  # the torque a one-step delay applies next (either loop's)
        self._fmu_loop, self.coupling = self._coupling(coupling, loop)
        self._hold = self.coupling == "one-step delay" and self._fmu_loop is None
        if self._hold and loop == "compiled":
            raise ValueError(f"loop='compiled': controller {controller.name!r} with a delayed "
                             "coupling runs in the Python loop")
        if self._fmu_loop is not None:
            self._compiled = None
            self.loop = "compiled" if self._fmu_loop.compiled else "python"
            return
        self._compiled = None if self._hold else self._compiled_loop(loop)
        self.loop = "python" if self._compiled is None else "compiled"

    def _coupling(self, coupling: str | None, loop: str):
        """The run's controller-FMU loop (or None) and its coupling, as RunResult states it."""
        law = self.controller.fmu_law()
        if law is None:
            return None, "one-step delay" if coupling == "delayed" else "direct"
        from .fmu_loop import ControllerFmuLoop

        own = law.adapter.coupling
        if coupling == "direct" and own != "direct":
            raise ValueError(f"coupling='direct': controller FMU {self.controller.name!r} has "
                             f"no direct feedthrough ({own}); its torques lag a step")
        hold = coupling == "delayed" and own == "direct"
        fmu_loop = ControllerFmuLoop(law, self.plant, self.dt, self._held, hold=hold,
                                     compiled=self._compiles(loop))
        return fmu_loop, "one-step delay" if hold else own

    def _compiles(self, loop: str) -> bool:
        """Whether ``loop`` makes this run's steps compiled, for a controller that can be."""
        return loop == "compiled" or (loop == "auto" and (
            self.n >= AUTO_COMPILED_STEPS or "numba" in sys.modules))

    def _compiled_loop(self, loop: str):
        """The run's compiled loop, or None for the Python one."""
        law = self.controller.compiled_law()
        if loop == "python" or (law is None and loop == "auto"):
            return None
        if law is None:
            raise ValueError(f"loop='compiled': controller {self.controller.name!r} "
                             f"({type(self.controller).__name__}) has no compiled law "
                             "(docs/api.md, 'Your own controller, compiled')")
        if not self._compiles(loop):
            return None
        from . import compiled  # numba loads only for runs that use it

        try:
            return compiled.CompiledLoop(self.plant.compiled_binding(), law, self.dt,
                                         self._table, self._out, self._tau)
        except compiled.LawCompileError as exc:
            if loop == "compiled":
                raise
            warnings.warn(f"{exc}; controller {self.controller.name!r} runs in the Python "
                          "loop", RuntimeWarning, stacklevel=3)
            return None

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
        self._k, self._fail = 0, None
        self._held[:] = (0.0, 0.0)
        if self._fmu_loop is not None:
            reason = self._fmu_loop.start()
            if reason:  # this run ends here; a batch goes on with the next
                self._fail = (0.0, reason, 0, "error")

    @property
    def can_snapshot(self) -> bool:
        """Whether :meth:`snapshot` captures the controller too (a controller FMU may not
        get and set its state)."""
        return self._fmu_loop is None or self._fmu_loop.controller.description.can_snapshot

    def snapshot(self) -> Snapshot:
        """Capture plant, controller and log at the current point (see :meth:`restore`)."""
        k, fmu_loop = self._k, self._fmu_loop
        snap = Snapshot(k=k, fmu_state=self.plant.get_state(), xc=tuple(self._xc),
                        outputs=self._out[:k].copy(), torque=self._tau[:k].copy(),
                        held=tuple(self._held),
                        controller_state=None if fmu_loop is None else fmu_loop.snapshot())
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
        self._k, self._fail = snap.k, None
        self._held[:] = snap.held
        if self._fmu_loop is not None:
            self._fmu_loop.restore(snap.controller_state)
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
            if self._fmu_loop is not None:
                self._fmu_loop.free_state(snap.controller_state)
        self._snapshots.clear()
        if self._fmu_loop is not None:
            self._fmu_loop.close()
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
            self._k = self._steps(self._k, min(k_stop, self._k + _CHUNK))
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
        return k

    def _steps(self, k0: int, k1: int) -> int:
        """The steps [k0, k1) in the run's loop; returns the next k (k1 unless it failed)."""
        fmu_loop, loop = self._fmu_loop, self._compiled
        if fmu_loop is not None and not fmu_loop.compiled:
            return fmu_loop.steps(k0, k1, self._rows, self._out, self._tau,
                                  self.divergence_bound ** 2, self._fmu_loop_failed)
        if fmu_loop is not None:
            k, code = fmu_loop.compiled_steps(k0, k1, self._table, self._out, self._tau,
                                              self.divergence_bound)
            loop = fmu_loop.compiled_loop
        elif loop is None:
            return self._python_steps(k0, k1)
        else:
            try:
                k, code = loop.run(k0, k1, self._xc, self.divergence_bound)
            except Exception as exc:  # a law's IndexError from numba's bound check
                return self._controller_raised(int(loop.fail[2]), exc)
        if code:
            self._compiled_failure(k, code, loop)
        return k

    def _fmu_loop_failed(self, k: int, reason: str | None, n_logged: int, fmu: bool = False,
                         status: str = "diverged") -> None:
        """A failure of the controller-FMU loop; no reason: the outputs are off the bound."""
        self._fail_at(k, self._output_problem() if reason is None else reason, n_logged,
                      fmu=fmu, status=status)

    def _compiled_failure(self, k: int, code: int, loop) -> None:
        """The same failure as the Python loops report for a compiled loop's ``code`` (its
        ``y`` the last outputs read, its ``fail`` a non-finite torque pair)."""
        from . import compiled as c

        names = self.plant.fmi_names
        if code == c.GET_FAILED:
            self._fail_at(k, f"{names['get']} failed", k, fmu=True)
        elif code == c.OFF_BOUND:
            # the message names the outputs the plant's buffer holds in the Python loop
            self.plant.outputs[:] = loop.y.tolist()
            self._fail_at(k, self._output_problem(), k)
        elif code == c.NON_FINITE_TORQUE:
            tau1, tau2 = (float(v) for v in loop.fail[:2])
            self._fail_at(k, f"non-finite controller torque ({tau1!r}, {tau2!r}); "
                          "not sent to the FMU", k)
        elif code == c.SET_FAILED:
            self._fail_at(k, f"{names['set']} of the torques failed", k, fmu=True)
        elif code == c.STEP_FAILED:
            self._fail_at(k - 1, f"{names['step']} failed", k, fmu=True)
        else:  # a call of the controller FMU's own
            k_fail, reason = self._fmu_loop.call_failure(k, code)
            self._fail_at(k_fail, reason, k, status="error")

    def _python_steps(self, k0: int, k1: int) -> int:
        """The per-step loop over [k0, k1) in Python."""
        read_outputs, write_inputs, do_step = self.plant.step_calls()
        names = self.plant.fmi_names  # the C functions, for failure reasons
        y, u, dt, warning = self.plant.outputs, self.plant.inputs, self.dt, int(FmiStatus.WARNING)
        out_log, tau_log, isfinite = self._out, self._tau, math.isfinite
        torque, derivative = self.controller.torque, self.controller.state_derivative
        rows, xc, bound2 = self._rows, self._xc, self.divergence_bound ** 2
        two_states, ix, iy = len(xc) == 2, _X, _Y
        hold, held = self._hold, self._held
        k = k0
        try:
            for k in range(k0, k1):
                t = k * dt
                if read_outputs() > warning:
                    self._fail_at(k, f"{names['get']} failed", k, fmu=True)
                    return k
                out_log[k] = y
                r = rows[k]
                ex, ey = r[XD] - y[ix], r[YD] - y[iy]
                if not ex * ex + ey * ey <= bound2:  # also catches NaN outputs
                    self._fail_at(k, self._output_problem(), k)
                    return k
                tau1, tau2 = torque(t, xc, y, r)
                if not (isfinite(tau1) and isfinite(tau2)):
                    self._fail_at(k, f"non-finite controller torque ({tau1!r}, {tau2!r}); "
                                  "not sent to the FMU", k)
                    return k
                if hold:  # the torque of the step before acts now
                    tau1, tau2, held[0], held[1] = held[0], held[1], tau1, tau2
                u[0] = tau1
                u[1] = tau2
                tau_log[k] = u
                if write_inputs() > warning:
                    self._fail_at(k, f"{names['set']} of the torques failed", k, fmu=True)
                    return k
                if two_states:
                    d0, d1 = derivative(t, xc, y, r)
                    xc[0] += dt * d0
                    xc[1] += dt * d1
                elif xc:
                    for i, d in enumerate(derivative(t, xc, y, r)):
                        xc[i] += dt * d
                if do_step(t, dt) > warning:
                    self._fail_at(k, f"{names['step']} failed", k + 1, fmu=True)
                    return k + 1
        except Exception as exc:  # the controller's code: the FMI calls return a status
            return self._controller_raised(k, exc)
        return k1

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
        if self._fmu_loop is not None:
            tau = self._fmu_loop.final_torque(n, y, r) or self._tau[n - 1]
        else:
            try:
                tau = self.controller.torque(n * self.dt, self._xc, y, r)
            except Exception as exc:
                self._controller_raised(n, exc)
                return
            tau = tuple(self._held) if self._hold else tau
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
                                    self._out[:n_logged].copy(), self._tau[:n_logged].copy())
        metrics = None
        if n_logged >= 2:
            metrics = tracking_metrics(log.t, log.ex, log.ey, log.torque)
        return RunResult(controller=self.controller.name, t_end=self.t_end, dt=self.dt,
                         status=status, t_fail=t_fail, reason=reason, log=log,
                         metrics=metrics, fp=self.fp, t_perturb=self.t_perturb,
                         wall_time=wall_time, loop=self.loop, coupling=self.coupling)


def simulate(controller: Controller, t_end: float, dt: float = DEFAULT_DT, *,
             fp: float = 1.0, t_perturb: float = 0.0, q0: Sequence[float] = (0.0, 0.0),
             divergence_bound: float = DEFAULT_DIVERGENCE_BOUND, plant: Plant | None = None,
             reference: ReferenceTable | None = None,
             overrides: Mapping[str, float] | None = None,
             progress: Callable[[int, int], None] | None = None,
             loop: str = "auto", coupling: str | None = None) -> RunResult:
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
    divergence_bound, plant, reference, loop, coupling
        As :class:`Master` takes them (a plant given is left open); the result's ``loop``
        and ``coupling`` say which ran.
    overrides, progress : optional
        Other plant parameter start values; ``progress(k, n)`` called every few thousand steps.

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
                    divergence_bound=divergence_bound, loop=loop, coupling=coupling)
    try:
        master.start(q0=q0, fp=fp, t_perturb=t_perturb, overrides=overrides)
        master.run_until(progress=progress)
        return master.result(wall_time=time.perf_counter() - wall)
    finally:
        master.free()
