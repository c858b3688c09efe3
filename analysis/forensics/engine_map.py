"""The forensics' map on the study's Dask engine: each run on a worker, with that worker's FMU copy and plant."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path

from scara_cosim.engine import Engine

from .fit import RunMapper
from .runs import ForensicRun
from .thresholds import FpScan

__all__ = ["engine_run_mapper", "engine_concurrency", "FORENSICS_MODULES"]

#: What a worker of the forensics imports for its runs (``Engine(preload=...)``).
FORENSICS_MODULES = ("scara_cosim.analysis.forensics.engine_map",)


def _here(item, fmu: str):
    """``item`` (a ForensicRun or a FpScan) pointed at the FMU file of this process."""
    if isinstance(item, FpScan):
        return dataclasses.replace(item, config=item.config.replace(fmu=fmu))
    if isinstance(item, ForensicRun):
        return item.replace(fmu=fmu)
    raise TypeError(f"the forensics maps ForensicRun or FpScan items, not {type(item).__name__}")


def _on_worker(item, handle, function: Callable, stepper: str):
    context = handle.context()
    return function(_here(item, context.fmu), plant=context.plant(), stepper=stepper)


def engine_run_mapper(engine: Engine, fmu: str | Path, stepper: str = "auto") -> RunMapper:
    """A :data:`~scara_cosim.analysis.forensics.fit.RunMapper` that runs every item on ``engine``.

    The FMU goes to the workers once (:meth:`Engine.register_fmu`); each run uses the
    worker's copy and its reusable co-simulation plant, so ``function`` must accept a
    ``plant`` and a ``stepper`` keyword (as :func:`~scara_cosim.analysis.forensics.runs.run_indexes`
    and :func:`~scara_cosim.analysis.forensics.thresholds.scan_fp` do): ``stepper`` is the
    co-simulation loop (:data:`scara_cosim.sim.steppers.STEPPERS`).
    """
    handle = engine.register_fmu(fmu)

    def mapper(function: Callable, items: Sequence, progress=None) -> list:
        return engine.map(_on_worker, list(items), handle, function, stepper,
                          progress=progress)

    return mapper


def engine_concurrency(engine: Engine) -> int:
    """Hypotheses to fit at once: two per worker thread keep every worker busy."""
    return 1 if engine.in_process else 2 * engine.threads()
