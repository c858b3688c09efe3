"""One forensic run: a picklable configuration of modelling choices, and the four indexes it gives."""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping

import numpy as np

from scara_cosim.control import make_controller
from scara_cosim.fmi import Plant
from scara_cosim.model import nominal_parameters
from scara_cosim.sim import DEFAULT_DT, RunResult, simulate, simulate_continuous
from scara_cosim.study import EXPERIMENTS

from .reference import run_reference

__all__ = ["LOOPS", "RULES", "INDEXES", "ForensicRun", "RunIndexes", "run_indexes",
           "rectangle_indexes"]

#: How the controller meets the plant: held over each step (the co-simulation), or
#: evaluated inside the ODE at every solver stage on the model-exchange FMU.
LOOPS = ("sampled", "continuous")
#: How ISE and ITSE are summed from the samples of a sampled run.
RULES = ("trapezoid", "rectangle")
#: The four targets, in residual order.
INDEXES = (("ise", "x"), ("ise", "y"), ("itse", "x"), ("itse", "y"))


def _pairs(value: Mapping | tuple) -> tuple:
    items = value.items() if isinstance(value, Mapping) else value
    return tuple(sorted((str(k), v if not isinstance(v, list) else tuple(v)) for k, v in items))


@dataclasses.dataclass(frozen=True)
class ForensicRun:
    """Everything that defines one run of experiment 1 for the forensics (hashable, picklable).

    Attributes
    ----------
    controller : str
        Registry name of the law.
    gains : tuple of (name, value) pairs
        Constructor arguments other than the model (scalars or 2-tuples).
    model : tuple of (name, value) pairs
        Changes to the controller's nominal model (:class:`PlantParameters` fields), e.g.
        ``(("fc1", 0.0), ("fc2", 0.0))`` for a law that compensates no friction.
    plant : tuple of (name, value) pairs
        FMU parameter values different from the defaults.
    q0 : tuple of 2 floats
        Start pose (the arm starts at rest).
    dt : float
        Communication (sampling) step of a sampled run, in s.
    t_end : float
        Run length in s.
    loop : str
        One of :data:`LOOPS`.
    rule : str
        One of :data:`RULES`; a continuous run integrates the indexes exactly instead.
    fmu : str or None
        FMU path (resolved by the caller so that workers never build it).
    """

    controller: str
    gains: tuple = ()
    model: tuple = ()
    plant: tuple = ()
    q0: tuple = (0.0, 0.0)
    dt: float = DEFAULT_DT
    t_end: float = EXPERIMENTS[1].t_end
    loop: str = "sampled"
    rule: str = "trapezoid"
    fmu: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "gains", _pairs(self.gains))
        object.__setattr__(self, "model", _pairs(self.model))
        object.__setattr__(self, "plant", _pairs(self.plant))
        object.__setattr__(self, "q0", tuple(float(v) for v in self.q0))
        if self.loop not in LOOPS:
            raise ValueError(f"loop={self.loop!r} is not one of {LOOPS}")
        if self.rule not in RULES:
            raise ValueError(f"rule={self.rule!r} is not one of {RULES}")
        if not (math.isfinite(self.dt) and self.dt > 0.0):
            raise ValueError(f"dt={self.dt!r} must be finite and > 0")
        if not (math.isfinite(self.t_end) and self.t_end >= self.dt):
            raise ValueError(f"t_end={self.t_end!r} must be finite and >= dt")

    def replace(self, **changes) -> ForensicRun:
        """This configuration with some fields changed."""
        return dataclasses.replace(self, **changes)

    def build_controller(self):
        """A fresh controller object for this run."""
        gains = dict(self.gains)
        if self.model:
            gains["params"] = dataclasses.replace(nominal_parameters(), **dict(self.model))
        return make_controller(self.controller, **gains)


@dataclasses.dataclass(frozen=True)
class RunIndexes:
    """The indexes of one run, or why it has none.

    Attributes
    ----------
    status : str
        "ok" or "diverged".
    values : tuple of 4 floats
        ISE_x, ISE_y, ITSE_x, ITSE_y (order of :data:`INDEXES`); NaN when not ok.
    reason : str
        Why the run failed, "" when ok.
    wall_time : float
        Seconds the run took in its worker.
    """

    status: str
    values: tuple[float, float, float, float]
    reason: str = ""
    wall_time: float = 0.0

    @property
    def ok(self) -> bool:
        return self.status == "ok" and all(math.isfinite(v) and v > 0.0 for v in self.values)

    def as_nested(self) -> dict:
        """``{"ise": {"x", "y"}, "itse": {"x", "y"}}`` (None for missing values)."""
        out: dict = {"ise": {}, "itse": {}}
        for (kind, axis), v in zip(INDEXES, self.values):
            out[kind][axis] = float(v) if math.isfinite(v) else None
        return out


def rectangle_indexes(result: RunResult) -> tuple[float, float, float, float]:
    """ISE and ITSE as left rectangle sums over the communication points of a run."""
    log = result.log
    dt = np.diff(log.t)
    t = log.t[:-1]
    ex2, ey2 = log.ex[:-1] ** 2, log.ey[:-1] ** 2
    return (float(dt @ ex2), float(dt @ ey2), float(dt @ (t * ex2)), float(dt @ (t * ey2)))


def _sampled(config: ForensicRun, plant: Plant | None, stepper: str) -> RunIndexes:
    own = plant is None
    plant = Plant(config.fmu) if own else plant
    try:
        res = simulate(config.build_controller(), config.t_end, config.dt, q0=config.q0,
                       plant=plant, reference=run_reference(config.t_end, config.dt),
                       overrides=dict(config.plant) or None, stepper=stepper)
    finally:
        if own:
            plant.close()
    if not res.ok or res.metrics is None:
        return RunIndexes("diverged", (math.nan,) * 4, f"t={res.t_fail}: {res.reason}")
    m = res.metrics
    if config.rule == "rectangle":
        return RunIndexes("ok", rectangle_indexes(res))
    return RunIndexes("ok", (m.ise_x, m.ise_y, m.itse_x, m.itse_y))


def _continuous(config: ForensicRun) -> RunIndexes:
    params = dataclasses.replace(nominal_parameters(), **dict(config.plant))
    res = simulate_continuous(config.build_controller(), config.t_end, q0=config.q0,
                              plant_params=params, fmu=config.fmu)
    if not res.ok:
        return RunIndexes("diverged", (math.nan,) * 4, f"t={res.t_fail}: {res.reason}")
    return RunIndexes("ok", (*res.ise, *res.itse))


def run_indexes(config: ForensicRun, plant: Plant | None = None,
                stepper: str = "auto") -> RunIndexes:
    """Run ``config`` in this process and return its indexes; never raises on divergence.

    ``plant`` is a co-simulation instance to reuse for a sampled run (re-initialised and
    left open); a continuous run opens its own model-exchange instance. ``stepper`` is the
    co-simulation loop of a sampled run (:data:`scara_cosim.sim.steppers.STEPPERS`; the
    config's own ``loop`` says sampled or continuous). A bad configuration (unknown
    controller or gain) still raises ``ValueError``.
    """
    wall = time.perf_counter()
    out = (_continuous(config) if config.loop == "continuous"
           else _sampled(config, plant, stepper))
    return dataclasses.replace(out, wall_time=time.perf_counter() - wall)
