"""Worker side of a sweep: one run to one result row, on a plant instance that each worker keeps."""

from __future__ import annotations

import dataclasses
import functools
import threading
from pathlib import Path

import numpy as np
from distributed import WorkerPlugin, get_worker

from . import _core
from .measurement import MeasuredController
from .plan import RunPoint, gain_columns
from .sampling import noise_table
from .spec import SweepSpec

__all__ = ["RunSetup", "WorkerContext", "run_point", "run_chunk", "PlantPlugin",
           "plugin_name", "worker_context"]

_REFERENCE_CACHE = 2  # a chunk is contiguous in plan order, so mostly one dt at a time


@dataclasses.dataclass(frozen=True)
class RunSetup:
    """What every run of a sweep shares, resolved on the client (picklable, small).

    Built by :meth:`from_spec`; workers never parse the spec or build the study.
    """

    t_end: float
    error_bound: float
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

    @classmethod
    def from_spec(cls, spec: SweepSpec) -> RunSetup:
        return cls(t_end=spec.t_end, error_bound=spec.error_bound,
                   perturbation=spec.perturbation, noise=spec.noise, limits=spec.limits,
                   seed=spec.seed, max_error=spec.max_error, after=spec.after,
                   controllers=tuple((k, spec.controller_spec(k)) for k in spec.controllers),
                   gain_columns=tuple(gain_columns(spec).items()),
                   dt_gridded=spec.dt_gridded, uncertain=tuple(u.name for u in spec.uncertain))


class _ListedReference(_core.ReferenceTable):
    """A reference whose rows-as-lists are computed once and shared by the runs on it."""

    @functools.cached_property
    def _lists(self) -> list[list[float]]:
        return self.rows.tolist()

    def rows_as_lists(self) -> list[list[float]]:
        return self._lists  # read only: the master and the laws never write to a row


class WorkerContext:
    """One process's FMU, plant instances (one per thread) and reference tables.

    Parameters
    ----------
    fmu : str or Path
        The FMU; extracted once in this process, on the first plant.
    """

    def __init__(self, fmu: str | Path) -> None:
        self.fmu = str(fmu)
        self._local = threading.local()
        self._plants: list = []
        self._refs: dict[tuple[float, float], _ListedReference] = {}
        self._laws: dict = {}
        self._lock = threading.Lock()

    def plant(self):
        """This thread's plant instance, created on first use and then reused."""
        plant = getattr(self._local, "plant", None)
        if plant is None:
            plant = _core.Plant(self.fmu, instance_name=f"sweep-{len(self._plants)}")
            with self._lock:
                self._plants.append(plant)
            self._local.plant = plant
        return plant

    def reference(self, t_end: float, dt: float) -> _ListedReference:
        """The flower on ``k dt``, k = 0..round(t_end / dt), as the master would build it."""
        key = (t_end, dt)
        with self._lock:
            ref = self._refs.get(key)
        if ref is None:
            n = int(round(t_end / dt))
            t = np.arange(n + 1) * dt
            base = _core.FlowerTrajectory().joint_references(t, _core.nominal_parameters())
            ref = _ListedReference(base.t, base.rows)
            with self._lock:
                while len(self._refs) >= _REFERENCE_CACHE:
                    self._refs.pop(next(iter(self._refs)))
                self._refs[key] = ref
        return ref

    def law(self, spec, gains: tuple):
        """The controller object of ``spec`` with ``gains``; laws are stateless, so shared."""
        key = (spec, gains)
        law = self._laws.get(key)
        if law is None:
            law = (spec.with_gains(**dict(gains)) if gains else spec).build()
            self._laws[key] = law
        return law

    def close(self) -> None:
        """Free every plant instance."""
        with self._lock:
            plants, self._plants = self._plants, []
        for plant in plants:
            plant.close()


def _quantities(setup: RunSetup, point: RunPoint) -> dict:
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


def _judge(setup: RunSetup, res) -> tuple[str, str, float | None, float | None]:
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


def run_point(setup: RunSetup, point: RunPoint, context: WorkerContext) -> dict:
    """Run one point on this thread's plant and return its result row."""
    law = context.law(dict(setup.controllers)[point.controller], point.gains)
    if setup.noise is not None or setup.limits is not None:
        n_rows = int(round(setup.t_end / point.dt)) + 1
        noise = (noise_table(setup.seed, point.sample, n_rows, *setup.noise)
                 if setup.noise is not None else None)
        law = MeasuredController(law, point.dt, noise, setup.limits)
    plant_values = dict(point.plant)
    fp, t_perturb = setup.perturbation or (plant_values.pop("FP", 1.0), 0.0)
    row = {"run_id": point.run_id, "controller": point.controller, "sample": point.sample,
           **_quantities(setup, point)}
    try:
        res = _core.simulate(law, setup.t_end, point.dt, fp=fp, t_perturb=t_perturb,
                             error_bound=setup.error_bound, plant=context.plant(),
                             reference=context.reference(setup.t_end, point.dt),
                             overrides=plant_values or None)
    except _core.PlantError as exc:
        row.update(status="rejected", reason=str(exc), ise_x=None, ise_y=None, itse_x=None,
                   itse_y=None, max_error=None, t_fail=0.0, wall_time=0.0)
        return row
    status, reason, max_error, t_fail = _judge(setup, res)
    m = res.metrics
    row.update(status=status, reason=reason,
               ise_x=None if m is None else m.ise_x, ise_y=None if m is None else m.ise_y,
               itse_x=None if m is None else m.itse_x, itse_y=None if m is None else m.itse_y,
               max_error=max_error, t_fail=t_fail, wall_time=res.wall_time)
    return row


def plugin_name(digest: str) -> str:
    """Name of the worker plugin that holds the FMU of SHA-256 ``digest``."""
    return f"scara-cosim-fmu-{digest[:16]}"


class PlantPlugin(WorkerPlugin):
    """Dask worker plugin: writes the FMU into the worker's folder once, keeps a WorkerContext.

    It is sent to every worker, also to one that joins or is restarted later, so a worker
    never needs the client's file system. Registered as idempotent under a name made from
    the FMU's digest, so sweeps that share an FMU share the extraction.
    """

    idempotent = True

    def __init__(self, fmu_bytes: bytes, digest: str) -> None:
        self.fmu_bytes, self.digest = fmu_bytes, digest
        self.name = plugin_name(digest)
        self.context: WorkerContext | None = None

    def setup(self, worker) -> None:
        folder = Path(worker.local_directory) / "scara-cosim"
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"{self.digest[:16]}.fmu"
        path.write_bytes(self.fmu_bytes)
        self.context = WorkerContext(path)

    def teardown(self, worker) -> None:
        if self.context is not None:
            self.context.close()


def worker_context(name: str, worker=None) -> WorkerContext:
    """The WorkerContext of plugin ``name`` on ``worker`` (default: the one running this task)."""
    plugin = (get_worker() if worker is None else worker).plugins.get(name)
    if plugin is None or plugin.context is None:
        raise RuntimeError(f"worker plugin {name!r} is not set up on this worker")
    return plugin.context


def run_chunk(points: tuple[RunPoint, ...], setup: RunSetup, plugin: str) -> list[dict]:
    """The Dask task: run consecutive points on the worker's plant, return their rows."""
    context = worker_context(plugin)
    return [run_point(setup, p, context) for p in points]
