"""Experiment 2's robustness study: the largest tolerated FP per controller and the plant's ceilings."""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Iterable, Mapping

import numpy as np

from scara_cosim.control import Controller, ControllerError
from scara_cosim.engine import Engine, TaskFailed, engine_for
from scara_cosim.fmi import Plant
from scara_cosim.model import PlantParameters, fp_ceiling, fp_ceiling_at, nominal_parameters
from scara_cosim.model.dynamics import inertia_determinant
from scara_cosim.sim import DEFAULT_DT, Master, RunResult
from scara_cosim.sim.fmu_controller import controller_for_run

from .experiments import (EXPERIMENTS, TOLERATED_ERROR, located_controller,
                          ship_controller_fmus, task_fmu)
from .specs import as_spec
from .paper import PAPER_FP_TOLERATED

__all__ = [
    "FP_SEARCH_TOL",
    "ToleranceCriterion",
    "Evaluation",
    "FpSearchResult",
    "FailedSearch",
    "trajectory_ceiling",
    "search_fp",
    "search_all",
]


#: Default width in FP of the final bracket of the search.
FP_SEARCH_TOL = 0.5


@dataclasses.dataclass(frozen=True)
class ToleranceCriterion:
    """When a controller "tolerates" a perturbation FP (default of docs/experiments.md).

    The run must complete (the FMU discards a step whose state is non-finite or leaves M
    positive definite, and the master stops on non-finite torques), the logged state must
    be finite, det M(q2, FP) > 0 on every logged sample after the perturbation, and the
    tracking-error norm must stay below ``tolerated_error`` from the perturbation to the end.

    Attributes
    ----------
    tolerated_error : float
        Bound on sqrt(ex^2 + ey^2) after the perturbation, in m; default
        :data:`~scara_cosim.study.experiments.TOLERATED_ERROR`.
    """

    tolerated_error: float = TOLERATED_ERROR

    def __post_init__(self) -> None:
        if not self.tolerated_error > 0.0:
            raise ValueError(f"tolerated_error={self.tolerated_error!r} must be > 0")

    def judge(self, result: RunResult, t_perturb: float,
              params: PlantParameters | None = None) -> tuple[bool, str, float]:
        """Apply the criterion to a run.

        Returns
        -------
        tolerated : bool
        why : str
            The first condition that failed, "" when tolerated.
        max_error : float
            Largest error norm logged after the perturbation (m); NaN if none.
        """
        log = result.log
        after = log.t >= t_perturb
        norm = log.error_norm[after]
        max_error = float(norm.max()) if norm.size else math.nan
        if result.status != "ok":
            # "error": the controller's (or a plant call's) own failure, not the dynamics
            what = "failed" if result.status == "error" else "diverged"
            return False, f"run {what} at t={result.t_fail}: {result.reason}", max_error
        if not (np.all(np.isfinite(log.outputs)) and np.all(np.isfinite(log.torque))):
            return False, "non-finite state or torque", max_error
        params = nominal_parameters() if params is None else params
        q2 = log.outputs[after, 1]
        if q2.size and np.any(inertia_determinant(q2, params, result.fp) <= 0.0):
            return False, "M(q) not positive definite on the trajectory", max_error
        if not max_error < self.tolerated_error:
            return False, f"error norm {max_error:.4g} m >= {self.tolerated_error} m", max_error
        return True, "", max_error


def trajectory_ceiling(q2: np.ndarray, params: PlantParameters | None = None) -> float:
    """Ceiling along visited elbow angles: the smallest
    :func:`~scara_cosim.model.dynamics.fp_ceiling_at` over the samples."""
    return float(fp_ceiling_at(np.cos(np.asarray(q2, dtype=float)), params).min())


@dataclasses.dataclass(frozen=True)
class Evaluation:
    """One candidate FP of a search."""

    fp: float
    tolerated: bool
    why: str
    status: str
    t_fail: float | None
    max_error: float


@dataclasses.dataclass(frozen=True)
class FpSearchResult:
    """Largest tolerated FP of one controller.

    Attributes
    ----------
    controller : str
    fp_tolerated : float or None
        Largest FP found tolerated (None if even FP = 1 fails); the true boundary lies in
        [fp_tolerated, fp_failed) within ``tol``.
    fp_failed : float or None
        Smallest FP above it found not tolerated (None if the whole range passed).
    tol : float
        Bracket width the bisection stopped at.
    fp_range : tuple of float
        Searched interval [1, upper end].
    trajectory_ceiling : float
        Ceiling along this controller's nominal (FP = 1) trajectory after the perturbation time.
    reference_ceiling : float
        Ceiling along the reference's q2d after the perturbation time.
    global_ceiling : float
        Ceiling over all q2 (:func:`scara_cosim.model.dynamics.fp_ceiling`).
    paper_fp : float or None
        The paper's value.
    monotone : bool
        False when a tolerated FP was found above a failed one on the coarse grid.
    evaluations : tuple of Evaluation
    wall_time : float
    steps_simulated, steps_saved : int
        Steps run, and steps the snapshot at the perturbation time saved.
    criterion : ToleranceCriterion
    stepper : str
        Which step engine made the steps: "compiled" or "python".
    note : str
        What the search did differently, once: "" or why it simulated every candidate
        from t = 0 (a controller FMU that cannot get and set its state).
    status : str
        "ok": the search ended (:class:`FailedSearch` is one that did not).
    """

    controller: str
    fp_tolerated: float | None
    fp_failed: float | None
    tol: float
    fp_range: tuple[float, float]
    trajectory_ceiling: float
    reference_ceiling: float
    global_ceiling: float
    paper_fp: float | None
    monotone: bool
    evaluations: tuple[Evaluation, ...]
    wall_time: float
    steps_simulated: int
    steps_saved: int
    criterion: ToleranceCriterion
    stepper: str = "python"
    note: str = ""
    status: str = "ok"

    def to_dict(self) -> dict:
        """JSON-ready mapping (robustness.json entry)."""
        # the result file's key of the step engine is "loop" (docs/result-files.md)
        out = {"loop" if k == "stepper" else k: v for k, v in dataclasses.asdict(self).items()}
        out["evaluations"] = [dataclasses.asdict(e) for e in self.evaluations]
        return out


@dataclasses.dataclass(frozen=True)
class FailedSearch:
    """A controller's FP search that did not end, and why: the worker processes running it
    died (a controller FMU that ends its host), or the search raised. The other
    controllers' searches are kept beside it.

    Attributes
    ----------
    controller : str
    reason : str
    status : str
        Always "error".
    """

    controller: str
    reason: str
    status: str = "error"

    def to_dict(self) -> dict:
        """JSON-ready mapping (robustness.json entry)."""
        return dataclasses.asdict(self)


def _do_steps(result: RunResult) -> int:
    """doStep calls a run made from t = 0: a complete run logs its last sample without a
    step after it; a failed one stops at the sample whose step (or check) failed."""
    return len(result.log) - (1 if result.status == "ok" else 0)


class _Search:
    """A master paused at the perturbation time, replayed for each candidate FP.

    When the master cannot snapshot its controller (a controller FMU without
    get/set state), each candidate is simulated from t = 0 instead, the same steps:
    [0, t_perturb] at FP = 1, then FP set, as a restored snapshot has it. A run that
    failed before the perturbation (``early``) is every candidate's result: FP acts on
    nothing before t_perturb.
    """

    def __init__(self, master: Master, t_perturb: float, criterion: ToleranceCriterion,
                 early: RunResult | None = None):
        self.master, self.t_perturb, self.criterion = master, t_perturb, criterion
        self.k_perturb = int(round(t_perturb / master.dt))
        self.early = early
        self.snap = master.snapshot() if master.can_snapshot and early is None else None
        self.evaluations: list[Evaluation] = []
        # doStep calls made so far: the run to the perturbation time (or to its failure)
        self.steps = self.k_perturb if early is None else _do_steps(early)

    @property
    def note(self) -> str:
        """Why the candidates were simulated from t = 0, or ""."""
        if self.snap is not None or self.early is not None:
            return ""
        return (f"controller FMU {self.master.controller.name} cannot get and set its state "
                "(canGetAndSetFMUstate is false): every candidate FP was simulated from t = 0")

    def _from_start(self, fp: float) -> None:
        m, bound = self.master, self.master.divergence_bound
        m.start(fp=1.0, t_perturb=self.t_perturb)
        if m.run_until(self.t_perturb):
            # FP set at t_perturb as a restore sets it: the step that ends there is made
            # (and checked) at FP = 1 on both paths
            m.plant.set_values({"FP": float(fp)})
            m.fp = float(fp)
            m.divergence_bound = self.criterion.tolerated_error
            m.run_until()
        m.divergence_bound = bound

    def run(self, fp: float) -> tuple[Evaluation, RunResult]:
        m = self.master
        if self.early is not None:
            res = self.early
        elif self.snap is None:
            self._from_start(fp)
            res = m.result()
            self.steps += _do_steps(res)
        else:
            m.restore(self.snap, fp=fp, divergence_bound=self.criterion.tolerated_error)
            m.run_until()
            res = m.result()
            self.steps += _do_steps(res) - self.snap.k
        ok, why, err = self.criterion.judge(res, self.t_perturb)
        ev = Evaluation(float(fp), ok, why, res.status, res.t_fail, err)
        self.evaluations.append(ev)
        return ev, res


def _bracket(grid_results: list[Evaluation]) -> tuple[int | None, bool]:
    """Index of the highest tolerated grid point, and whether the grid is monotone."""
    flags = [e.tolerated for e in grid_results]
    best = max((i for i, f in enumerate(flags) if f), default=None)
    first_fail = next((i for i, f in enumerate(flags) if not f), None)
    monotone = first_fail is None or best is None or best < first_fail
    return best, monotone


def search_fp(controller: str, *, criterion: ToleranceCriterion | None = None,
              tol: float = FP_SEARCH_TOL, t_perturb: float = EXPERIMENTS[2].t_perturb,
              t_end: float = EXPERIMENTS[2].t_end, dt: float = DEFAULT_DT,
              fp_max: float | None = None, coarse: int = 8,
              gains: Mapping[str, object] | None = None, fmu: str | None = None,
              stepper: str = "auto", located: str | None = None, variable_map=None,
              saturate: Callable[[Controller], Controller] | None = None) -> FpSearchResult:
    """Largest tolerated FP on [1, fp_max] by a coarse scan then bisection to ``tol``.

    [0, t_perturb] is simulated once; each candidate restores the FMU state, the
    controller state and the log at t_perturb, sets FP and simulates [t_perturb, t_end].

    Parameters
    ----------
    controller : str
        Registry name, import path ``package.module:ClassName`` or controller FMU.
    criterion : ToleranceCriterion, optional
        Default (docs/experiments.md): error norm below ``TOLERATED_ERROR`` afterwards.
    tol : float
        Width of the final bracket in FP.
    t_perturb, t_end, dt : float
        Experiment 2's timing (:data:`~scara_cosim.study.experiments.EXPERIMENTS`).
    fp_max : float, optional
        Upper end; default the ceiling along the controller's nominal trajectory.
    coarse : int
        Intervals of the coarse scan, which guards against a non-monotone response.
    gains, fmu, stepper, located, variable_map : optional
        Controller arguments; FMU path; the step engine (:data:`~scara_cosim.sim.STEPPERS`);
        where this process has the controller FMU (a worker's), and that FMU's map.
    saturate : callable, optional
        Wraps the built law as a study with limits does (the sweeps' torque limits:
        :class:`~scara_cosim.sweep.measurement.MeasuredController`).

    Returns
    -------
    FpSearchResult

    See Also
    --------
    search_all, ToleranceCriterion

    Examples
    --------
    >>> from scara_cosim.study import ToleranceCriterion, search_fp
    >>> loose = ToleranceCriterion(tolerated_error=1.0)
    >>> search_fp("pd", t_perturb=0.25, t_end=0.5, tol=20.0, criterion=loose).tol
    20.0
    """
    if not tol > 0.0:
        raise ValueError(f"tol={tol!r} must be > 0")
    criterion = ToleranceCriterion() if criterion is None else criterion
    wall = time.perf_counter()
    law = controller_for_run(controller, gains, located, variable_map)
    master = Master(law if saturate is None else saturate(law), t_end, dt,
                    plant=Plant(fmu), stepper=stepper)
    try:
        master.start(fp=1.0, t_perturb=t_perturb)
        # a run that fails before the perturbation (the controller's own error, a NaN
        # torque) is the search's one result, reported as the run reports it
        early = None if master.run_until(t_perturb) else master.result()
        search = _Search(master, t_perturb, criterion, early)
        nominal_ev, nominal = search.run(1.0)
        traj_ceiling, ref_ceiling = _ceilings(master, nominal, t_perturb)
        hi = traj_ceiling if fp_max is None else float(fp_max)
        lo_fp, hi_fp, monotone = _locate(search, nominal_ev, 1.0, hi, tol, coarse)
        return FpSearchResult(
            controller=controller, fp_tolerated=lo_fp, fp_failed=hi_fp, tol=tol,
            fp_range=(1.0, hi), trajectory_ceiling=traj_ceiling,
            reference_ceiling=ref_ceiling, global_ceiling=fp_ceiling(),
            # changed gains or saturated torques are no longer the paper's controller
            paper_fp=None if gains or saturate else PAPER_FP_TOLERATED.get(controller),
            monotone=monotone,
            evaluations=tuple(search.evaluations), wall_time=time.perf_counter() - wall,
            steps_simulated=search.steps,
            steps_saved=0 if search.snap is None else
            search.k_perturb * (len(search.evaluations) - 1), criterion=criterion,
            stepper=master.stepper, note=search.note)
    finally:
        master.free()  # snapshots first: they belong to the plant instance
        master.plant.close()


def _ceilings(master: Master, nominal: RunResult, t_perturb: float) -> tuple[float, float]:
    """Ceilings after t_perturb along the nominal run's q2 and along the reference's q2d."""
    ref_q2 = master.reference.column("q2d")[master.t_grid >= t_perturb]
    # A controller that fails even at FP = 1 visits no q2 after t_perturb: use the
    # global ceiling then, which bounds every pose.
    q2_after = nominal.log.outputs[nominal.log.t >= t_perturb, 1]
    traj = trajectory_ceiling(q2_after) if q2_after.size else fp_ceiling()
    return traj, trajectory_ceiling(ref_q2)


def _locate(search: _Search, nominal: Evaluation, lo: float, hi: float, tol: float,
            coarse: int) -> tuple[float | None, float | None, bool]:
    if not nominal.tolerated:
        return None, lo, True
    grid = np.linspace(lo, hi, max(1, coarse) + 1)
    evs = [nominal] + [search.run(fp)[0] for fp in grid[1:]]
    best, monotone = _bracket(evs)
    if best == len(grid) - 1:
        return float(grid[-1]), None, monotone
    a, b = float(grid[best]), float(grid[best + 1])
    while b - a > tol:
        mid = 0.5 * (a + b)
        if search.run(mid)[0].tolerated:
            a = mid
        else:
            b = mid
    return a, b, monotone


def _search_on_worker(job: tuple, fmu, controller_fmus) -> FpSearchResult | FailedSearch:
    """The engine's task: one controller's search on a plant of the worker's FMU copy; a
    search that raises is a :class:`FailedSearch` (deterministic: no retry would help),
    so that it costs its own result alone."""
    name, kwargs = job
    try:
        return search_fp(name, **kwargs, fmu=fmu.context().fmu,
                         located=located_controller(controller_fmus, name))
    except ControllerError:  # a worker that cannot import the controller: a usage error
        raise
    except Exception as exc:
        text = (str(exc).strip().splitlines() or [""])[0]
        return FailedSearch(name, f"the search raised {type(exc).__name__}"
                            + (f": {text}" if text else ""))


def _lost_search(job: tuple, reason: str) -> FailedSearch:
    """The result of a search whose every worker died."""
    return FailedSearch(job[0], reason)


def search_all(controllers: Iterable, *, workers: int = 2,
               progress: Callable[[int, int], None] | None = None,
               engine: Engine | None = None, scheduler: str | None = None,
               **kwargs) -> dict[str, FpSearchResult | FailedSearch]:
    """:func:`search_fp` for several controllers, one engine task each.

    ``controllers`` holds registry names, import paths ``package.module:ClassName`` or
    :class:`~scara_cosim.study.specs.ControllerSpec` objects; results are keyed by
    name, path or spec key. Each worker process imports a path's module again. Extra
    keyword arguments go to :func:`search_fp` (its ``fmu`` is the FMU the
    workers receive a copy of). ``workers``, ``engine`` and ``scheduler`` choose where the
    searches run, as for :func:`~scara_cosim.study.experiments.run_tasks`;
    ``progress(done, total)`` is called as each search ends. A search that raised, or
    whose worker processes all died, is a :class:`FailedSearch` (``status`` "error") and
    the others go on.
    """
    specs = [as_spec(c) for c in controllers]
    fmu = task_fmu([kwargs.pop("fmu", None)])
    jobs = [(s.controller, {**kwargs, "gains": dict(s.gains), "variable_map": s.variable_map})
            for s in specs]
    with engine_for(engine, workers, scheduler, len(jobs)) as running:
        try:
            results = running.map(_search_on_worker, jobs, running.register_fmu(fmu),
                                  ship_controller_fmus(running, (s.controller for s in specs)),
                                  progress=progress, lost=_lost_search)
        except TaskFailed as exc:  # name the controller, not the task's number
            subject = f"the FP search of {specs[exc.index].key}"
            raise TaskFailed(exc.index, exc.reason, subject) from exc
    return dict(zip([s.key for s in specs], results))
