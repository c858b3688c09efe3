"""Worker side of a sweep: one run to one result row, on a plant instance that each worker keeps."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..engine import WorkerContext
from ..fmi import PlantError
from ..sim import simulate
from ..sim.fmu_controller import controller_for_run
from ..study.experiments import located_controller
from .measurement import MeasuredController
from .plan import RESULT_COLUMNS, SweepRun, gain_columns
from .sampling import noise_table
from .spec import SweepSpec

__all__ = ["SweepSetup", "run_point", "run_chunk", "lost_rows", "law"]


@dataclasses.dataclass(frozen=True)
class SweepSetup:
    """What every run of a sweep shares, resolved on the client (picklable, small).

    Built by :meth:`from_spec`; workers never parse the spec or build the study.
    """

    t_end: float
    divergence_bound: float
    perturbation: tuple[float, float] | None
    noise: tuple[float, float] | None
    limits: tuple[float, float] | None
    seed: int
    max_error: float
    after: float
    controllers: tuple  # (key, ControllerSpec) pairs
    gain_columns: tuple  # (gain name, column names) pairs
    dt_gridded: bool
    uncertain: tuple[str, ...]
    stepper: str = "auto"  # the step engine (scara_cosim.sim.steppers.STEPPERS)
    #: (name, handle) of each controller FMU the engine sent to the workers
    controller_fmus: tuple = ()

    @classmethod
    def from_spec(cls, spec: SweepSpec, stepper: str = "auto") -> SweepSetup:
        return cls(stepper=stepper, t_end=spec.t_end, divergence_bound=spec.divergence_bound,
                   perturbation=spec.perturbation, noise=spec.noise, limits=spec.limits,
                   seed=spec.seed, max_error=spec.max_error, after=spec.after,
                   controllers=tuple((k, spec.controller_spec(k)) for k in spec.controllers),
                   gain_columns=tuple(gain_columns(spec).items()),
                   dt_gridded=spec.dt_gridded, uncertain=tuple(u.name for u in spec.uncertain))


def _quantities(setup: SweepSetup, point: SweepRun) -> dict:
    row = {"dt": point.dt} if setup.dt_gridded else {}
    gains = dict(point.gains)
    for name, cols in setup.gain_columns:
        value = gains.get(name)
        if len(cols) == 1:
            row[cols[0]] = None if value is None else float(value)
        else:
            pair = (None, None) if value is None else (
                tuple(value) if isinstance(value, tuple) else (value, value))
            row.update({c: (None if v is None else float(v)) for c, v in zip(cols, pair)})
    row.update(dict(point.plant))
    return row


def _judge(setup: SweepSetup, res) -> tuple[str, str, float | None, float | None]:
    """Status, reason, max error after ``setup.after`` and t_fail of a finished run."""
    log = res.log
    window = log.t >= setup.after
    norms = log.error_norm[window]
    max_error = float(norms.max()) if norms.size else None
    if res.status != "ok":
        return res.status, res.reason, max_error, res.t_fail
    if max_error is not None and not max_error < setup.max_error:
        first = int(np.argmax(norms >= setup.max_error))
        return ("off-track", f"error norm {max_error:.4g} m >= {setup.max_error:g} m after "
                f"t = {setup.after:g} s", max_error, float(log.t[window][first]))
    return "ok", "", max_error, None


def law(context: WorkerContext, spec, gains: tuple, located: str | None = None):
    """The controller of ``spec`` with ``gains``, kept in ``context``: laws are stateless
    (a controller FMU opens an instance per run). ``located``: where this process has the
    controller FMU the spec names."""
    key = ("sweep-law", spec, gains)
    found = context.cache.get(key)
    if found is None:
        # not spec.with_gains(): a new spec checks itself on the path it was given, which a
        # worker on another machine does not have; the client checked these gains already
        found = controller_for_run(spec.controller, {**dict(spec.gains), **dict(gains)}, located,
                                   spec.variable_map)
        context.cache[key] = found
    return found


def run_point(setup: SweepSetup, point: SweepRun, context: WorkerContext) -> dict:
    """Run one point on this thread's plant and return its result row."""
    spec = dict(setup.controllers)[point.controller]
    controller = law(context, spec, point.gains,
                     located_controller(dict(setup.controller_fmus), spec.controller))
    if setup.noise is not None or setup.limits is not None:
        n_rows = int(round(setup.t_end / point.dt)) + 1
        noise = (noise_table(setup.seed, point.sample, n_rows, *setup.noise)
                 if setup.noise is not None else None)
        controller = MeasuredController(controller, point.dt, noise, setup.limits)
    plant_values = dict(point.plant)
    fp, t_perturb = setup.perturbation or (plant_values.pop("FP", 1.0), 0.0)
    row = _identity(setup, point)
    try:
        res = simulate(controller, setup.t_end, point.dt, fp=fp, t_perturb=t_perturb,
                       divergence_bound=setup.divergence_bound, plant=context.plant(),
                       reference=context.reference(setup.t_end, point.dt),
                       overrides=plant_values or None, stepper=setup.stepper)
    except PlantError as exc:
        return _without_run(setup, point, "rejected", str(exc))
    status, reason, max_error, t_fail = _judge(setup, res)
    m = res.metrics
    row.update(status=status, reason=reason,
               ise_x=None if m is None else m.ise_x, ise_y=None if m is None else m.ise_y,
               itse_x=None if m is None else m.itse_x, itse_y=None if m is None else m.itse_y,
               max_error=max_error, t_fail=t_fail, wall_time=res.wall_time, loop=res.stepper)
    return row


def _identity(setup: SweepSetup, point: SweepRun) -> dict:
    """The columns of a row that say which run it is."""
    return {"run_id": point.run_id, "controller": point.controller, "sample": point.sample,
            **_quantities(setup, point)}


def _without_run(setup: SweepSetup, point: SweepRun, status: str, reason: str) -> dict:
    """The row of a run that gave no result (the FMU refused it, or its worker died)."""
    return {**_identity(setup, point), **dict.fromkeys(RESULT_COLUMNS), "status": status,
            "reason": reason, "t_fail": 0.0, "wall_time": 0.0}


def lost_rows(setup: SweepSetup, points: tuple[SweepRun, ...], reason: str) -> list[dict]:
    """The rows of a chunk whose every worker died: status "error", no indexes."""
    return [_without_run(setup, p, "error", reason) for p in points]


def run_chunk(points: tuple[SweepRun, ...], setup: SweepSetup, fmu) -> list[dict]:
    """The Dask task: run consecutive points on the worker's plant, return their rows.

    ``fmu`` is the engine's handle of the FMU (``Engine.register_fmu``).
    """
    context = fmu.context()
    return [run_point(setup, p, context) for p in points]
