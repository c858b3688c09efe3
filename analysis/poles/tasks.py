"""The analysis's loops as independent tasks a mapper spreads over processes: poles at one FP, then each loop's limit."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

from scara_cosim.control import ControllerError
from scara_cosim.engine import Engine
from scara_cosim.model import nominal_parameters
from scara_cosim.study import ControllerSpec
from scara_cosim.study.context import ProgressFactory
from scara_cosim.study.experiments import located_controller, ship_controller_fmus

from scara_cosim.analysis.linear.fp_stability import FpSweep, StabilityLimit, linear_stability_limit
from scara_cosim.analysis.linear.linearisation import ControllerPoles, LinearisationPoint, controller_poles
from scara_cosim.analysis.sampled.loops import SampledResult, analyse_sampled, sampled_fp_limit
from scara_cosim.analysis.sampled.discrete import Limit

__all__ = ["TaskMapper", "FailedTask", "in_place", "engine_task_mapper", "PolesAt", "LimitSearch", "poles_at", "limit_of",
           "LoopAnalyses", "analyse_loops", "SampledAt", "SampledLimitSearch", "sampled_at",
           "sampled_limit_of", "SampledAnalyses", "analyse_sampled_loops", "ANALYSIS_MODULES"]

#: What a worker of the analysis imports for its tasks (``Engine(preload=...)``):
#: python-control (itself about a second of CPU) beside this module.
ANALYSIS_MODULES = ("scara_cosim.analysis.poles.tasks", "control")

#: ``mapper(function, items)`` returns ``[function(item, fmu, located) for item in items]``
#: in order, wherever it runs them; ``fmu`` is the FMU's path where each one runs, and
#: ``located`` where that process has the controller FMU the item's spec names (None for
#: a law, or here). An item that raised, or whose worker processes all died, is a
#: :class:`FailedTask` in the list.
#: (The forensics' runs use another contract: :data:`~scara_cosim.analysis.forensics.fit.RunMapper`.)
TaskMapper = Callable[[Callable, Sequence], list]


@dataclasses.dataclass(frozen=True)
class FailedTask:
    """What a mapper returns for an item that raised or whose workers died: why."""

    reason: str


def _attempt(function: Callable, item, fmu: str, located: str | None = None):
    """``function(item, fmu, located)``, or the :class:`FailedTask` of what it raised: one loop's
    failure (a controller's bug) costs that loop alone. A controller the process cannot
    import is a usage error, raised as it is."""
    try:
        return function(item, fmu, located)
    except ControllerError:
        raise
    except Exception as exc:
        text = (str(exc).strip().splitlines() or [""])[0]
        return FailedTask(f"{type(exc).__name__}" + (f": {text}" if text else ""))


def in_place(fmu: str) -> TaskMapper:
    """The mapper that runs every item here, in order, on ``fmu``."""
    def mapper(function: Callable, items: Sequence) -> list:
        return [_attempt(function, item, fmu) for item in items]

    return mapper


def _failures(tasks: Sequence, found: Sequence) -> dict[str, str]:
    """Spec key to the first reason among ``tasks`` (each with a ``spec``) that failed."""
    failed: dict[str, str] = {}
    for task, result in zip(tasks, found):
        if isinstance(result, FailedTask):
            failed.setdefault(task.spec.key, result.reason)
    return failed


@dataclasses.dataclass(frozen=True)
class PolesAt:
    """One loop's frozen-time poles at every point, with the plant's FP set to ``fp``."""

    spec: ControllerSpec
    fp: float
    points: tuple[LinearisationPoint, ...]


@dataclasses.dataclass(frozen=True)
class LimitSearch:
    """One loop's linear stability limit, bisected from its FP sweep."""

    spec: ControllerSpec
    sweep: FpSweep
    points: tuple[LinearisationPoint, ...]
    tol: float


def poles_at(task: PolesAt, fmu: str, located: str | None = None) -> ControllerPoles:
    """The task's poles; the controller is built from its spec where the task runs
    (a controller FMU from that process's copy, ``located``)."""
    plant = dataclasses.replace(nominal_parameters(), FP=task.fp)
    return controller_poles(task.spec.build(located), task.points, plant, fmu=fmu)


def limit_of(task: LimitSearch, fmu: str, located: str | None = None) -> StabilityLimit:
    """The task's limit (:func:`~scara_cosim.analysis.linear.fp_stability.linear_stability_limit`)."""
    return linear_stability_limit(task.spec.build(located), task.points, tol=task.tol,
                                  sweep=task.sweep, fmu=fmu, key=task.sweep.controller)


@dataclasses.dataclass(frozen=True)
class LoopAnalyses:
    """By spec key: poles on the nominal plant, the FP sweep, the linear limit; and why
    each loop left out of them failed."""

    nominal: dict[str, ControllerPoles]
    sweeps: dict[str, FpSweep]
    limits: dict[str, StabilityLimit]
    failed: dict[str, str] = dataclasses.field(default_factory=dict)


def analyse_loops(specs: Sequence[ControllerSpec], points: Sequence[LinearisationPoint],
                  fps: Sequence[float], tol: float, mapper: TaskMapper) -> LoopAnalyses:
    """Every loop's nominal poles, sweep over ``fps`` and limit, in two waves of tasks.

    The first wave is every (loop, FP) pair, the nominal FP among them (computed once
    when the grid holds it); the second, each loop's bisection, which needs its sweep.
    The results are those of computing each loop alone, in any order. A loop with a
    failed task is left out of every result, its reason in ``failed``.
    """
    points = tuple(points)
    fps = tuple(float(f) for f in fps)
    nominal_fp = float(nominal_parameters().FP)
    grid = fps if nominal_fp in fps else (nominal_fp, *fps)
    first = [PolesAt(spec, fp, points) for spec in specs for fp in grid]
    found_poles = mapper(poles_at, first)
    failed = _failures(first, found_poles)
    poles = iter(found_poles)
    by_fp = {spec.key: dict(zip(grid, poles)) for spec in specs}
    specs = [s for s in specs if s.key not in failed]
    sweeps = {s.key: FpSweep(s.key, fps, tuple(by_fp[s.key][f] for f in fps)) for s in specs}
    second = [LimitSearch(spec, sweeps[spec.key], points, tol) for spec in specs]
    found_limits = mapper(limit_of, second)
    failed.update(_failures(second, found_limits))
    keys = [s.key for s in specs if s.key not in failed]
    limits = {s.key: lim for s, lim in zip(specs, found_limits) if s.key not in failed}
    return LoopAnalyses({k: by_fp[k][nominal_fp] for k in keys},
                        {k: sweeps[k] for k in keys}, limits, failed)


@dataclasses.dataclass(frozen=True)
class SampledAt:
    """One loop sampled at ``dts``, with the plant's FP set to ``fp``
    (:func:`~scara_cosim.analysis.sampled.loops.analyse_sampled`)."""

    spec: ControllerSpec
    fp: float
    points: tuple[LinearisationPoint, ...]
    dts: tuple[float, ...]
    margins: bool
    nominal: bool


@dataclasses.dataclass(frozen=True)
class SampledLimitSearch:
    """One loop's FP limit sampled at ``dt``, bisected from its scan."""

    spec: ControllerSpec
    points: tuple[LinearisationPoint, ...]
    dt: float
    fps: tuple[float, ...]
    radii: tuple[float, ...]
    tol: float


def sampled_at(task: SampledAt, fmu: str, located: str | None = None) -> SampledResult:
    """The task's sampled loop; the controller is built from its spec where it runs."""
    plant = dataclasses.replace(nominal_parameters(), FP=task.fp)
    return analyse_sampled(task.spec.build(located), task.points, task.dts, plant,
                           margins=task.margins, nominal=task.nominal, fmu=fmu,
                           key=task.spec.key)


def sampled_limit_of(task: SampledLimitSearch, fmu: str, located: str | None = None) -> Limit:
    """The task's FP limit (:func:`~scara_cosim.analysis.sampled.loops.sampled_fp_limit`)."""
    return sampled_fp_limit(task.spec.build(located), task.points, task.dt, task.fps, task.radii,
                            task.tol, fmu=fmu)


@dataclasses.dataclass(frozen=True)
class SampledAnalyses:
    """By spec key: the nominal plant's sampled loop (at every dt asked for, with the dt
    limit), the sweep over FP at the first dt (radius, margins where computed), and the
    FP limit at that dt."""

    nominal: dict[str, SampledResult]
    sweeps: dict[str, tuple[SampledResult, ...]]
    fp_limits: dict[str, Limit]
    failed: dict[str, str] = dataclasses.field(default_factory=dict)


def analyse_sampled_loops(specs: Sequence[ControllerSpec], points: Sequence[LinearisationPoint],
                          fps: Sequence[float], margin_fps: Sequence[float],
                          dts: Sequence[float], tol: float, mapper: TaskMapper) -> SampledAnalyses:
    """Every loop's sampled analysis in two waves of tasks, as :func:`analyse_loops`.

    The first wave is every (loop, FP) pair of ``fps`` and the nominal FP: the nominal
    one at every dt of ``dts``, with margins and the dt limit (it stands in the sweep for
    the nominal FP), the others at ``dts[0]``, with margins where FP is in
    ``margin_fps``; the second, each loop's FP limit at ``dts[0]``. A loop with a failed
    task is left out, its reason in ``failed``.
    """
    points, dts = tuple(points), tuple(float(d) for d in dts)
    fps, margin_fps = tuple(float(f) for f in fps), {float(f) for f in margin_fps}
    nominal_fp = float(nominal_parameters().FP)
    first = [SampledAt(spec, nominal_fp, points, dts, True, True) for spec in specs]
    first += [SampledAt(spec, fp, points, dts[:1], fp in margin_fps, False)
              for spec in specs for fp in fps if fp != nominal_fp]
    results = mapper(sampled_at, first)
    failed = _failures(first, results)
    found = iter(results)
    nominal = {spec.key: next(found) for spec in specs}
    # the nominal FP's entry of a sweep is the nominal result (margins included)
    sweeps = {spec.key: tuple(nominal[spec.key] if fp == nominal_fp else next(found)
                              for fp in fps) for spec in specs}
    specs = [s for s in specs if s.key not in failed]
    second = [SampledLimitSearch(spec, points, dts[0], fps,
                                 tuple(r.at[0].radius for r in sweeps[spec.key]), tol)
              for spec in specs]
    found_limits = mapper(sampled_limit_of, second)
    failed.update(_failures(second, found_limits))
    keys = [s.key for s in specs if s.key not in failed]
    limits = {s.key: lim for s, lim in zip(specs, found_limits) if s.key not in failed}
    return SampledAnalyses({k: nominal[k] for k in keys}, {k: sweeps[k] for k in keys},
                           limits, failed)


def _on_worker(item, handle, function: Callable, controller_fmus: dict):
    located = located_controller(controller_fmus, item.spec.controller)
    return _attempt(function, item, handle.context().fmu, located)


def _lost(item, reason: str) -> FailedTask:
    return FailedTask(reason)


#: The progress line of each wave of the analysis's tasks, by the task's function: what
#: it computes and what it counts.
WAVES = {"poles_at": ("analysis: poles at each FP", "tasks"),
         "limit_of": ("analysis: FP limits", "loops"),
         "sampled_at": ("analysis: sampled poles", "tasks"),
         "sampled_limit_of": ("analysis: sampled FP limits", "loops"),
         "observe": ("analysis: check runs", "runs")}


def engine_task_mapper(engine: Engine, fmu: str,
                       progress: ProgressFactory | None = None) -> TaskMapper:
    """A mapper that runs each item as a task on ``engine``, with the FMU copy of the
    process it lands in (:meth:`~scara_cosim.engine.cluster.Engine.register_fmu`), and the
    controller FMUs its items' specs name sent there as a study's runs send them; an item
    whose every worker died is a :class:`FailedTask`. ``progress(label, unit)`` makes the
    progress callback of each wave of tasks (:data:`WAVES`: tasks done of the wave's)."""
    handle = engine.register_fmu(fmu)

    def mapper(function: Callable, items: Sequence) -> list:
        items = list(items)
        name = getattr(function, "func", function).__name__  # a partial: its function's
        label, unit = WAVES.get(name, (f"analysis: {name}", "tasks"))
        bar = progress(label, unit) if progress is not None and items else None
        controller_fmus = ship_controller_fmus(engine, (i.spec.controller for i in items))
        return engine.map(_on_worker, items, handle, function, controller_fmus, lost=_lost,
                          progress=bar)

    return mapper
