"""The analysis's loops as independent tasks a mapper spreads over processes: poles at one FP, then each loop's limit."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

from scara_cosim.engine import Engine
from scara_cosim.model import nominal_parameters
from scara_cosim.study import ControllerSpec

from .fp_stability import FpSweep, StabilityLimit, linear_stability_limit
from .linearisation import ControllerPoles, LinearisationPoint, controller_poles

__all__ = ["Mapper", "in_place", "engine_mapper", "PolesAt", "LimitSearch", "poles_at", "limit_of",
           "LoopAnalyses", "analyse_loops"]

#: ``mapper(function, items)`` returns ``[function(item, fmu) for item in items]`` in
#: order, wherever it runs them; ``fmu`` is the FMU's path where each one runs.
Mapper = Callable[[Callable, Sequence], list]


def in_place(fmu: str) -> Mapper:
    """The mapper that runs every item here, in order, on ``fmu``."""
    def mapper(function: Callable, items: Sequence) -> list:
        return [function(item, fmu) for item in items]

    return mapper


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


def poles_at(task: PolesAt, fmu: str) -> ControllerPoles:
    """The task's poles; the controller is built from its spec where the task runs."""
    plant = dataclasses.replace(nominal_parameters(), FP=task.fp)
    return controller_poles(task.spec.build(), task.points, plant, fmu=fmu)


def limit_of(task: LimitSearch, fmu: str) -> StabilityLimit:
    """The task's limit (:func:`~analysis.fp_stability.linear_stability_limit`)."""
    return linear_stability_limit(task.spec.build(), task.points, tol=task.tol,
                                  sweep=task.sweep, fmu=fmu, key=task.sweep.controller)


@dataclasses.dataclass(frozen=True)
class LoopAnalyses:
    """By spec key: poles on the nominal plant, the FP sweep, the linear limit."""

    nominal: dict[str, ControllerPoles]
    sweeps: dict[str, FpSweep]
    limits: dict[str, StabilityLimit]


def analyse_loops(specs: Sequence[ControllerSpec], points: Sequence[LinearisationPoint],
                  fps: Sequence[float], tol: float, mapper: Mapper) -> LoopAnalyses:
    """Every loop's nominal poles, sweep over ``fps`` and limit, in two waves of tasks.

    The first wave is every (loop, FP) pair, the nominal FP among them (computed once
    when the grid holds it); the second, each loop's bisection, which needs its sweep.
    The results are those of computing each loop alone, in any order.
    """
    points = tuple(points)
    fps = tuple(float(f) for f in fps)
    nominal_fp = float(nominal_parameters().FP)
    grid = fps if nominal_fp in fps else (nominal_fp, *fps)
    first = [PolesAt(spec, fp, points) for spec in specs for fp in grid]
    poles = iter(mapper(poles_at, first))
    by_fp = {spec.key: dict(zip(grid, poles)) for spec in specs}
    sweeps = {k: FpSweep(k, fps, tuple(found[f] for f in fps)) for k, found in by_fp.items()}
    second = [LimitSearch(spec, sweeps[spec.key], points, tol) for spec in specs]
    limits = dict(zip((s.key for s in specs), mapper(limit_of, second)))
    return LoopAnalyses({k: found[nominal_fp] for k, found in by_fp.items()}, sweeps, limits)


def _on_worker(item, handle, function: Callable):
    return function(item, handle.context().fmu)


def engine_mapper(engine: Engine, fmu: str) -> Mapper:
    """A mapper that runs each item as a task on ``engine``, with the FMU copy of the
    process it lands in (:meth:`~scara_cosim.engine.cluster.Engine.register_fmu`)."""
    handle = engine.register_fmu(fmu)

    def mapper(function: Callable, items: Sequence) -> list:
        return engine.map(_on_worker, list(items), handle, function)

    return mapper
