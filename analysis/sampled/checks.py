"""The limits the sampled analysis predicts, checked by co-simulation: runs across each predicted dt and FP limit.

Each run is experiment 1's (the flower from the stretched start, at full or quick length)
with the sample time or the plant's FP (acting from t = 0, as in the analysis) changed;
it counts as tolerated by the sweeps' success rule (docs/sweep.md): it completes and its
tracking-error norm stays below :data:`~scara_cosim.study.experiments.TOLERATED_ERROR`
over the second half. Runs are judged where they run, so only a few numbers travel back.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import math
from collections.abc import Sequence

import numpy as np

from scara_cosim.control import is_fmu_path
from scara_cosim.model import nominal_parameters
from scara_cosim.study import ControllerSpec, ExperimentRun, ToleranceCriterion, run_task

from scara_cosim.analysis.linear.linearisation import LinearisationPoint
from scara_cosim.analysis.numbers import finite_or_none
from scara_cosim.analysis.sampled.loops import DT_RANGE, loops_at
from scara_cosim.analysis.sampled.discrete import LoopSystems, spectral_radius
from scara_cosim.analysis.poles.tasks import FailedTask

__all__ = ["DT_FACTORS", "FP_FACTORS", "CEILING_FRACTIONS", "CheckRun", "Observation",
           "observe", "ObservedLimit", "dt_grid", "fp_grid", "observed_limit", "COULOMB",
           "without_coulomb", "needs_counterfactual", "outliving_run", "LimitChecks",
           "check_limits"]

#: The sample times run, as factors of the predicted dt limit (a run costs about 4 us a
#: step whatever dt is, so a limit far below the run's dt makes the dearest checks).
DT_FACTORS = (0.5, 0.9, 1.1, 2.0)
#: The FP values run, as factors of a predicted FP limit ...
FP_FACTORS = (0.8, 0.95, 1.05, 1.25)
#: ... or, for a loop predicted stable to the ceiling, as fractions of the ceiling.
CEILING_FRACTIONS = (0.5, 0.9, 0.99)


@dataclasses.dataclass(frozen=True, kw_only=True)
class CheckRun:
    """One run of a check: the study key and spec, and what it changes (built by
    keyword; the step engine is the batch's, given to :func:`observe`)."""

    spec: ControllerSpec
    quantity: str          # "dt" or "fp"
    value: float
    t_end: float
    dt: float
    fp: float
    points: tuple[LinearisationPoint, ...]
    systems: tuple[LoopSystems, ...] | None = None   # the loop linearised at this FP, if known
    overrides: tuple = ()                          # plant parameters changed for this run


@dataclasses.dataclass(frozen=True)
class Observation:
    """What a check run showed.

    Attributes
    ----------
    value : float
        The dt or FP it ran at.
    tolerated : bool
    why : str
        The first condition that failed ("" when tolerated).
    max_error : float
        Largest tracking-error norm over the second half, m (NaN if nothing was logged).
    status : str
        The run's status (docs/result-files.md).
    radius : float
        The linearised loop's prediction at this run's dt and FP: the largest |z| of the
        sampled loop over the analysis's points (> 1: unstable somewhere on the flower).
    unstable_points : int
        How many of the points have |z| >= 1.
    mean_growth : float
        ``mean(ln radius_i) / dt`` over the points, 1/s: the growth rate of a loop that
        moves slowly along the flower through those frozen loops (< 0: it decays on the
        whole, whatever it gains where it is unstable).
    velocity_reversals : int
        Sign changes of the faster-reversing joint's velocity over the second half: each
        one switches the Coulomb friction the linearisation leaves out.
    steps : int
        Co-simulation steps the run made.
    surface_over_beta : float or None
        For a sliding-mode law: the median over the second half of |s_i| / beta_i, the
        larger joint's, with s replayed from the log as the master computed it. At
        |s| = beta the reaching law's slope is a quarter of its slope at s = 0, the one the
        linearisation takes.
    """

    value: float
    tolerated: bool
    why: str
    max_error: float
    status: str
    radius: float
    unstable_points: int
    mean_growth: float
    velocity_reversals: int
    steps: int
    surface_over_beta: float | None = None

    def to_dict(self) -> dict:
        return {k: finite_or_none(v) for k, v in dataclasses.asdict(self).items()}

    def time_constant(self, dt: float) -> float:
        """``dt / |ln radius|``: the time in which the slowest linear mode grows or decays
        by e."""
        return dt / abs(math.log(self.radius)) if self.radius != 1.0 else math.inf


def observe(run: CheckRun, fmu: str, located: str | None = None,
            stepper: str = "auto") -> Observation:
    """Run one check on ``fmu`` with ``stepper`` (:data:`scara_cosim.sim.steppers.STEPPERS`)
    and judge it (the check's task on a worker); a controller FMU runs from ``located``,
    the copy of the process it runs in, as a study's runs do."""
    task = ExperimentRun(run.spec.controller, run.t_end, run.dt, fp=run.fp,
                         gains=dict(run.spec.gains), fmu=fmu, stepper=stepper,
                         overrides=run.overrides, variable_map=run.spec.variable_map)
    result = run_task(task, located=located)
    half = 0.5 * run.t_end
    tolerated, why, max_error = ToleranceCriterion().judge(result, half)
    plant = dataclasses.replace(nominal_parameters(), FP=run.fp)
    controller = run.spec.build(located)
    if run.systems is not None:
        radii = np.array([spectral_radius(b.sampled(run.dt)) for b in run.systems])
    else:  # a controller FMU's law at this dt is stepped here, where the FMU is
        with loops_at(controller, run.points, plant, fmu=fmu) as systems:
            radii = np.array([spectral_radius(b.sampled(run.dt)) for b in systems])
    second = result.log.outputs[result.log.t >= half, 2:4]
    reversals = int(np.max(np.sum(np.diff(np.sign(second), axis=0) != 0, axis=0))) \
        if len(second) > 1 else 0
    mean_growth = float(np.mean(np.log(radii)) / run.dt)
    # the surface is replayed (in Python, a step at a time) only where it explains
    # something: a run that outlives its unstable linear loop, on the flower's average too
    surface = (_surface_over_beta(controller, result, half)
               if tolerated and np.max(radii) >= 1.0 and mean_growth >= 0.0 else None)
    return Observation(float(run.value), bool(tolerated), why, float(max_error),
                       result.status, float(np.max(radii)), int(np.sum(radii >= 1.0)),
                       mean_growth, reversals,
                       max(0, result.log.t.size - 1), surface)


def _surface_over_beta(controller, result, after: float) -> float | None:
    """The median |s| / beta over the second half of a sliding-mode law's run."""
    if not hasattr(controller, "sliding_surface") or result.log.t.size == 0:
        return None
    log, dt = result.log, result.dt
    xc = np.array(controller.initial_state(), dtype=float)
    beta = np.asarray(controller.gains()["beta"], dtype=float)
    ratios = []
    for k in range(log.t.size):
        y, r = log.outputs[k], log.reference[k]
        if log.t[k] >= after:
            ratios.append(np.max(np.abs(controller.sliding_surface(xc, y, r)) / beta))
        xc = xc + dt * np.asarray(controller.state_derivative(log.t[k], xc, y, r), dtype=float)
    finite = [v for v in ratios if math.isfinite(v)]
    return float(np.median(finite)) if finite else None


@dataclasses.dataclass(frozen=True)
class ObservedLimit:
    """The runs of one check, in increasing value, and the bracket they give."""

    runs: tuple[Observation, ...]

    @property
    def tolerated(self) -> float | None:
        """The largest value tolerated with every smaller one of the grid tolerated."""
        best = None
        for o in self.runs:
            if not o.tolerated:
                break
            best = o.value
        return best

    @property
    def failed(self) -> float | None:
        """The smallest value not tolerated (None when every run was)."""
        return next((o.value for o in self.runs if not o.tolerated), None)

    def to_dict(self) -> dict:
        return {"tolerated": self.tolerated, "failed": self.failed,
                "runs": [o.to_dict() for o in self.runs]}


def dt_grid(predicted: float | None, top: float) -> tuple[float, ...]:
    """The sample times across a predicted dt limit (below ``top`` when there is none)."""
    if predicted is None:
        return tuple(top * f for f in (0.25, 0.5, 1.0))
    return tuple(predicted * f for f in DT_FACTORS)


def fp_grid(predicted: float | None, ceiling: float) -> tuple[float, ...]:
    """The FP values across a predicted FP limit, from 1 (the nominal plant: FP is a
    factor on its inertia) to below the ceiling; near the ceiling when the loop is
    predicted stable to it."""
    if predicted is None:
        return tuple(ceiling * f for f in CEILING_FRACTIONS)
    values = (max(1.0, predicted * f) for f in FP_FACTORS)
    return tuple(dict.fromkeys(v for v in values if v < ceiling))


def outliving_run(limit: ObservedLimit, predicted: float | None) -> Observation | None:
    """The run the report explains as outliving its linear loop: the largest tolerated one
    at or above the predicted limit (None without a prediction)."""
    if predicted is None:
        return None
    return max((o for o in limit.runs if o.tolerated and o.value >= predicted),
               key=lambda o: o.value, default=None)


def observed_limit(observations: Sequence[Observation]) -> ObservedLimit:
    """The observations of one check, ordered by value."""
    return ObservedLimit(tuple(sorted(observations, key=lambda o: o.value)))


#: The plant's Coulomb friction levels (docs/fmu.md), zeroed in a counterfactual run.
COULOMB = ("fc1", "fc2")


def without_coulomb(run: CheckRun) -> CheckRun:
    """The same run with no Coulomb friction in the plant, nor in the law's model when the
    law has one (its ``params``), so that a compensation does not add what is gone."""
    spec = run.spec
    if "params" in inspect.signature(type(spec.build())).parameters:
        model = dict(spec.gains).get("params") or nominal_parameters()
        spec = spec.with_gains(params=dataclasses.replace(model, **dict.fromkeys(COULOMB, 0.0)))
    return dataclasses.replace(run, spec=spec, overrides=tuple((n, 0.0) for n in COULOMB))


def needs_counterfactual(o: Observation) -> bool:
    """A run that outlives its unstable linear loop with neither the flower's average nor
    a saturated reaching law to account for it: friction is the suspect, and a run
    without it tells."""
    return (o.tolerated and o.radius >= 1.0 and o.mean_growth >= 0.0
            and not (o.surface_over_beta is not None and o.surface_over_beta > 1.0))


@dataclasses.dataclass(frozen=True)
class LimitChecks:
    """By spec key: the runs across the predicted dt limit and across the FP limit, and
    by (quantity, key) the run without Coulomb friction of the check's
    :func:`outliving_run`, when that one needs it (:func:`needs_counterfactual`)."""

    dt: dict[str, ObservedLimit]
    fp: dict[str, ObservedLimit]
    t_end: float
    without_friction: dict[tuple[str, str], Observation] = dataclasses.field(
        default_factory=dict)
    failed: dict[str, str] = dataclasses.field(default_factory=dict)

    @property
    def steps(self) -> int:
        """Co-simulation steps of every run."""
        return (sum(o.steps for found in (self.dt, self.fp) for limit in found.values()
                    for o in limit.runs)
                + sum(o.steps for o in self.without_friction.values()))


def check_limits(specs: Sequence[ControllerSpec], points: Sequence[LinearisationPoint],
                 nominal: dict, fp_limits: dict, run_dt: float, ceiling: float, t_end: float,
                 mapper, stepper: str = "auto") -> LimitChecks:
    """Run every spec across its predicted dt limit (nominal plant) and its predicted FP
    limit (at ``run_dt``), all as one batch of ``mapper``'s tasks; then, as a second
    batch, the runs without Coulomb friction the reasons need.

    ``nominal`` maps keys to the nominal plant's
    :class:`~scara_cosim.analysis.sampled.loops.SampledResult` (its dt limit and systems) and
    ``fp_limits`` to the predicted FP limits (:class:`~scara_cosim.analysis.sampled.discrete.Limit`).
    """
    runs, points = [], tuple(points)
    for spec in specs:
        found = nominal[spec.key]
        # a law's systems travel with the runs; a controller FMU's law is stepped at the
        # run's dt on the worker (its systems keep the dts probed where they were made)
        systems = None if is_fmu_path(spec.controller) else found.systems
        runs += [CheckRun(spec=spec, quantity="dt", value=dt, t_end=t_end, dt=dt, fp=1.0,
                          points=points, systems=systems)
                 for dt in dt_grid(found.dt_limit.limit, DT_RANGE[1])]
        runs += [CheckRun(spec=spec, quantity="fp", value=fp, t_end=t_end, dt=run_dt, fp=fp,
                          points=points)
                 for fp in fp_grid(fp_limits[spec.key].limit, ceiling)]
    judge = functools.partial(observe, stepper=stepper)  # the batch's, not each run's
    observed = mapper(judge, runs)
    # a spec with a failed run (its worker died) is left out of the checks, with why
    failed: dict[str, str] = {}
    for run, obs in zip(runs, observed):
        if isinstance(obs, FailedTask):
            failed.setdefault(run.spec.key, obs.reason)
    specs = [s for s in specs if s.key not in failed]
    by = {(q, s.key): [] for q in ("dt", "fp") for s in specs}
    for run, obs in zip(runs, observed):
        if run.spec.key not in failed:
            by[run.quantity, run.spec.key].append((run, obs))
    limits = {where: observed_limit([o for _, o in found]) for where, found in by.items()}
    predicted = {("dt", s.key): nominal[s.key].dt_limit.limit for s in specs}
    predicted |= {("fp", s.key): fp_limits[s.key].limit for s in specs}
    suspects = {}
    for where, found in by.items():
        explained = outliving_run(limits[where], predicted[where])
        if explained is not None and needs_counterfactual(explained):
            suspects[where] = next(r for r, o in found if o is explained)
    second = mapper(judge, [without_coulomb(r) for r in suspects.values()])
    return LimitChecks({s.key: limits["dt", s.key] for s in specs},
                       {s.key: limits["fp", s.key] for s in specs}, float(t_end),
                       {w: o for w, o in zip(suspects, second) if not isinstance(o, FailedTask)},
                       failed)
