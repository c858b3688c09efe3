"""What each Dask worker keeps between tasks: the FMU extracted once, plant instances, reference tables.

Dask itself is imported only where a worker's plugin is reached (:mod:`.plugin`,
:func:`worker_context`), so that work run in this process never loads distributed.
"""

from __future__ import annotations

import dataclasses
import functools
import threading
from pathlib import Path

import numpy as np

from ..fmi import Plant
from ..model import FlowerTrajectory, ReferenceTable, nominal_parameters

__all__ = ["WorkerContext", "plugin_name", "worker_context", "FmuOnWorkers",
           "FmuHere"]

_REFERENCE_CACHE = 2  # a chunk is contiguous in plan order, so mostly one dt at a time


class _ListedReference(ReferenceTable):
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

    Attributes
    ----------
    fmu : str
        Path of the FMU in this process.
    cache : dict
        For the layers above: objects worth keeping between tasks (e.g. controllers,
        which hold no state).
    """

    def __init__(self, fmu: str | Path) -> None:
        self.fmu = str(fmu)
        self.cache: dict = {}
        self._local = threading.local()
        self._plants: list[Plant] = []
        self._refs: dict[tuple[float, float], _ListedReference] = {}
        self._lock = threading.Lock()

    def plant(self) -> Plant:
        """This thread's plant instance, created on first use and then reused."""
        plant = getattr(self._local, "plant", None)
        if plant is None:
            plant = Plant(self.fmu, instance_name=f"worker-{len(self._plants)}")
            with self._lock:
                self._plants.append(plant)
            self._local.plant = plant
        return plant

    def reference(self, t_end: float, dt: float) -> ReferenceTable:
        """The flower on ``k dt``, k = 0..round(t_end / dt), as the master would build it."""
        key = (t_end, dt)
        with self._lock:
            ref = self._refs.get(key)
        if ref is None:
            n = int(round(t_end / dt))
            base = FlowerTrajectory().joint_references(np.arange(n + 1) * dt,
                                                       nominal_parameters())
            ref = _ListedReference(base.t, base.rows)
            with self._lock:
                while len(self._refs) >= _REFERENCE_CACHE:
                    self._refs.pop(next(iter(self._refs)))
                self._refs[key] = ref
        return ref

    def close(self) -> None:
        """Free every plant instance."""
        with self._lock:
            plants, self._plants = self._plants, []
        for plant in plants:
            plant.close()


def plugin_name(digest: str) -> str:
    """Name of the worker plugin that holds the FMU of SHA-256 ``digest``."""
    return f"scara-cosim-fmu-{digest[:16]}"


def worker_context(name: str, worker=None) -> WorkerContext:
    """The WorkerContext of plugin ``name`` on ``worker`` (default: the one running this task)."""
    if worker is None:
        from distributed import get_worker

        worker = get_worker()
    plugin = worker.plugins.get(name)
    if plugin is None or plugin.context is None:
        raise RuntimeError(f"worker plugin {name!r} is not set up on this worker")
    return plugin.context


@dataclasses.dataclass(frozen=True)
class FmuOnWorkers:
    """Handle to the FMU a :class:`PlantPlugin` keeps on every Dask worker (picklable).

    A task receives it as an argument and calls :meth:`context` on the worker it runs on.
    """

    plugin: str

    def context(self) -> WorkerContext:
        """The running worker's context (its FMU copy, plants and references)."""
        return worker_context(self.plugin)


class FmuHere:
    """The same handle for work run in this process: the context is held directly."""

    def __init__(self, context: WorkerContext) -> None:
        self._context = context

    def context(self) -> WorkerContext:
        """This process's context."""
        return self._context
