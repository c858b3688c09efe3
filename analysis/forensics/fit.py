"""Fitting a hypothesis to the paper's four indexes: bounded least squares on log(ours / paper), several starts.

The residual of a run is ``log(ours / paper)`` for ISE_x, ISE_y, ITSE_x, ITSE_y, so every
index counts by its relative error and no index dominates by its size. Free parameters
are fitted in their internal coordinates (log for gains), and the Jacobian is taken by
forward differences there: its singular values at the optimum say how well the four
numbers pin the parameters down (a small one is a direction the data cannot see).

The runs go through an :class:`Evaluator`, whose map over configurations is pluggable:
``serial_map`` here, a parallel engine in the pipeline. The points of one
finite-difference Jacobian are one batch, so they run in parallel when the map does.
"""

from __future__ import annotations

import dataclasses
import math
import threading
from collections.abc import Callable, Sequence

import numpy as np
from scipy.optimize import least_squares

from .hypotheses import Hypothesis
from .runs import ForensicRun, RunIndexes, run_indexes

__all__ = ["RunMapper", "serial_map", "Evaluator", "PENALTY", "log_residuals", "RoundCheck",
           "FitResult", "fit_hypothesis", "round_significant"]

#: ``mapper(function, items) -> list``, in the order of ``items``: each forensic run
#: (a ForensicRun or an FpScan) is passed to ``function`` as it is, a worker's mapper adding
#: its own plant, and a run that raised raises here. A mapper may take a keyword
#: ``progress``, a ``(done, total)`` callback as each item ends (the FP criteria's scans
#: pass one when a progress line is asked for). (The analysis's tasks use another
#: contract, :data:`~scara_cosim.analysis.poles.tasks.TaskMapper`: an FMU path per item, a
#: failure kept as a FailedTask.)
RunMapper = Callable[[Callable, Sequence], list]
#: Residual of each index of a failed run: a factor e^10 off, finite for the optimiser.
PENALTY = 10.0


def serial_map(function: Callable, items: Sequence, progress=None) -> list:
    """The map of this process: ``[function(x) for x in items]``; ``progress(done,
    total)`` after each."""
    out = []
    for x in items:
        out.append(function(x))
        if progress is not None:
            progress(len(out), len(items))
    return out


class Evaluator:
    """Runs configurations through a map, each distinct configuration once.

    Parameters
    ----------
    mapper : callable
        ``mapper(run, configs) -> list of RunIndexes``; :func:`serial_map` by default.
    run : callable
        The worker function, :func:`~scara_cosim.analysis.forensics.runs.run_indexes` by default.

    Attributes
    ----------
    runs : int
        Runs actually simulated (cache misses).
    run_time : float
        Sum of the runs' wall times in their workers, in s.
    """

    def __init__(self, mapper: RunMapper = serial_map,
                 run: Callable[[ForensicRun], RunIndexes] = run_indexes) -> None:
        self.mapper, self.run = mapper, run
        self._cache: dict[ForensicRun, RunIndexes] = {}
        # configurations a thread is running now, each with the event set when it is done:
        # fits on other threads wait for them instead of running them a second time
        self._running: dict[ForensicRun, threading.Event] = {}
        self._lock = threading.Lock()
        self.runs = 0
        self.run_time = 0.0

    def __call__(self, configs: Sequence[ForensicRun]) -> list[RunIndexes]:
        """Indexes of every configuration, in order (one batch through the map)."""
        while True:
            with self._lock:
                missing = [c for c in dict.fromkeys(configs) if c not in self._cache]
                if not missing:
                    return [self._cache[c] for c in configs]
                todo = [c for c in missing if c not in self._running]
                others = {self._running[c] for c in missing if c in self._running}
                mine = threading.Event()
                for c in todo:
                    self._running[c] = mine
            try:
                if todo:
                    self._simulate(todo)
            finally:
                with self._lock:
                    for c in todo:
                        del self._running[c]
                mine.set()
            for event in others:  # a run that failed there is run here on the next pass
                event.wait()

    def _simulate(self, todo: list[ForensicRun]) -> None:
        results = self.mapper(self.run, todo)
        with self._lock:
            for c, r in zip(todo, results):
                self._cache[c] = r
            self.runs += len(todo)
            self.run_time += sum(r.wall_time for r in results)


def log_residuals(indexes: RunIndexes, target: Sequence[float]) -> np.ndarray:
    """``log(ours / paper)`` per index; :data:`PENALTY` each for a run without indexes."""
    if not indexes.ok:
        return np.full(len(target), PENALTY)
    return np.log(np.asarray(indexes.values, dtype=float) / np.asarray(target, dtype=float))


def round_significant(value: float, figures: int) -> float:
    """``value`` rounded to ``figures`` significant figures (0 stays 0)."""
    if value == 0.0 or not math.isfinite(value):
        return value
    return float(f"{value:.{figures - 1}e}")


@dataclasses.dataclass(frozen=True)
class RoundCheck:
    """The fit's values rounded to a few significant figures, and how well they fit."""

    figures: int
    values: dict[str, float]
    indexes: RunIndexes
    max_abs_rel_error: float


@dataclasses.dataclass(frozen=True)
class FitResult:
    """The best point of one hypothesis and what is known about it.

    Attributes
    ----------
    hypothesis : Hypothesis
    values : dict
        Best free values (empty without free parameters).
    indexes : RunIndexes
        The run at those values.
    residuals : ndarray, shape (4,)
        log(ours / paper).
    singular_values : tuple of float
        Of the Jacobian of the residuals in the fit coordinates, at the optimum.
    round_checks : tuple of RoundCheck
        The optimum rounded to 1 and to 2 significant figures.
    starts : tuple of dict
        Each local fit: its start, its end and its max |rel error|.
    evaluations : int
        Runs the fit asked for (cached ones included).
    """

    hypothesis: Hypothesis
    values: dict[str, float]
    indexes: RunIndexes
    residuals: np.ndarray
    singular_values: tuple[float, ...]
    round_checks: tuple[RoundCheck, ...]
    starts: tuple[dict, ...]
    evaluations: int

    @property
    def rel_error(self) -> np.ndarray:
        """(ours - paper) / paper per index."""
        return np.expm1(self.residuals)

    @property
    def max_abs_rel_error(self) -> float:
        return float(np.max(np.abs(self.rel_error)))

    @property
    def condition(self) -> float | None:
        """s_max / s_min of the Jacobian; None without free parameters, inf when singular."""
        if not self.singular_values:
            return None
        s = self.singular_values
        return math.inf if s[-1] <= 0.0 else s[0] / s[-1]


class _Problem:
    """The least-squares problem of one hypothesis, with a batched difference Jacobian."""

    def __init__(self, hyp: Hypothesis, target, evaluator: Evaluator, step: float,
                 speculative: bool) -> None:
        self.hyp, self.target, self.evaluator = hyp, tuple(target), evaluator
        self.step, self.speculative = step, speculative
        self.lower = np.array([p.to_internal(p.lower) for p in hyp.free])
        self.upper = np.array([p.to_internal(p.upper) for p in hyp.free])
        self.evaluations = 0

    def _points(self, u: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
        pts, steps = [u], np.empty(u.size)
        for i in range(u.size):
            h = self.step if u[i] + self.step <= self.upper[i] else -self.step
            v = u.copy()
            v[i] += h
            pts.append(v)
            steps[i] = h
        return pts, steps

    def residuals_at(self, points: Sequence[np.ndarray]) -> list[np.ndarray]:
        configs = [self.hyp.config(self.hyp.values(p)) for p in points]
        self.evaluations += len(configs)
        return [log_residuals(r, self.target) for r in self.evaluator(configs)]

    def fun(self, u: np.ndarray) -> np.ndarray:
        points = self._points(u)[0] if self.speculative else [u]
        return self.residuals_at(points)[0]

    def jac(self, u: np.ndarray) -> np.ndarray:
        points, steps = self._points(u)
        res = self.residuals_at(points)
        return np.column_stack([(res[i + 1] - res[0]) / steps[i] for i in range(u.size)])


def fit_hypothesis(hyp: Hypothesis, target: Sequence[float], evaluator: Evaluator, *,
                   n_local: int | None = None, max_nfev: int = 30, step: float = 1e-3,
                   speculative: bool = False, tol: float = 1e-6,
                   good_enough: float = 0.01) -> FitResult:
    """Fit ``hyp`` to ``target`` (ISE_x, ISE_y, ITSE_x, ITSE_y).

    Every start point is run first (one batch); local fits (``least_squares``, trust
    region reflective, bounded) then start from the best of them, and from the next
    best while no fit has come within ``good_enough``, up to ``n_local`` fits.

    Parameters
    ----------
    hyp : Hypothesis
    target : sequence of 4 floats
        The paper's indexes.
    evaluator : Evaluator
    n_local : int, optional
        Local fits to run at most; the hypothesis' ``local_fits`` when omitted.
    max_nfev : int
        Residual evaluations allowed per local fit.
    step : float
        Forward-difference step in the fit coordinates (relative 1e-3 for a gain).
    speculative : bool
        Run the difference points with every residual evaluation (worth it when the map
        has at least n_free + 1 workers).
    tol : float
        ``ftol`` and ``xtol`` of the local fits.
    good_enough : float
        Max |rel error| below which no further start is tried.

    Returns
    -------
    FitResult
    """
    prob = _Problem(hyp, target, evaluator, step, speculative)
    starts = hyp.start_points()
    start_res = prob.residuals_at([np.array(hyp.internal(s)) for s in starts])
    if not hyp.free:
        return _result(prob, {}, start_res[0], np.zeros((4, 0)), ())
    order = np.argsort([float(r @ r) for r in start_res])
    records, best = [], None
    for k in order[:max(1, hyp.local_fits if n_local is None else n_local)]:
        u0 = np.clip(np.array(hyp.internal(starts[k])), prob.lower, prob.upper)
        sol = least_squares(prob.fun, u0, jac=prob.jac, bounds=(prob.lower, prob.upper),
                            method="trf", x_scale=1.0, ftol=tol, xtol=tol, gtol=1e-10,
                            max_nfev=max_nfev)
        records.append({"start": dict(starts[k]), "end": hyp.values(sol.x),
                        "max_abs_rel_error": float(np.max(np.abs(np.expm1(sol.fun)))),
                        "message": sol.message})
        if best is None or sol.cost < best.cost:
            best = sol
        if records[-1]["max_abs_rel_error"] < good_enough:
            break
    jac = prob.jac(best.x)
    return _result(prob, hyp.values(best.x), best.fun, jac, tuple(records))


def _result(prob: _Problem, values: dict[str, float], residuals: np.ndarray,
            jac: np.ndarray, starts: tuple) -> FitResult:
    hyp = prob.hyp
    best = prob.evaluator([hyp.config(values)])[0]
    sv = tuple(float(s) for s in np.linalg.svd(jac, compute_uv=False)) if jac.size else ()
    checks = []
    if values:
        rounded = [{k: _round_within(hyp, k, v, n) for k, v in values.items()} for n in (1, 2)]
        outs = prob.evaluator([hyp.config(r) for r in rounded])
        prob.evaluations += len(rounded)
        for n, r, out in zip((1, 2), rounded, outs):
            err = float(np.max(np.abs(np.expm1(log_residuals(out, prob.target)))))
            checks.append(RoundCheck(n, r, out, err))
    return FitResult(hypothesis=hyp, values=dict(values), indexes=best,
                     residuals=np.asarray(residuals, dtype=float), singular_values=sv,
                     round_checks=tuple(checks), starts=starts,
                     evaluations=prob.evaluations)


def _round_within(hyp: Hypothesis, name: str, value: float, figures: int) -> float:
    p = next(q for q in hyp.free if q.name == name)
    return min(p.upper, max(p.lower, round_significant(value, figures)))

