"""One sweep end to end: check the folder, run what is missing on Dask, then summary and report."""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import datetime
import hashlib
import time
from collections.abc import Callable
from pathlib import Path
from typing import TextIO

from ..engine import Engine, EngineError, RunProgress, WorkerContext
from ..engine.cluster import STEP_COST, chunk_size, split
from ..fmi import resolve_fmu
from ..fmi.instance import unpacked_fmu
from ..sim.result_file import write_json
from ..study.experiments import ship_controller_fmus
from .execute import SweepSetup, lost_rows, run_chunk, run_point
from .plan import plan_runs
from .spec import SweepSpec, load_spec
from .store import MANIFEST, RunStore, StoreError, open_manifest, read_runs
from .summary import summarize

__all__ = ["SweepOutcome", "fmu_identity", "run_sweep", "write_outputs", "rerun", "SPEC_COPY"]

SPEC_COPY = "spec.toml"  # the spec's text, kept beside sweep.json for rerun()


@dataclasses.dataclass(frozen=True)
class SweepOutcome:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    out : Path
    runs : int
        Runs in the sweep.
    ran, skipped : int
        Runs computed now, and runs already stored (``--resume``).
    wall_time : float
        Seconds of this call.
    summary : dict
        The content of ``summary.json``.
    files : dict
        Name to path of the files written.
    """

    out: Path
    runs: int
    ran: int
    skipped: int
    wall_time: float
    summary: dict
    files: dict


def fmu_identity(fmu: str | Path) -> dict:
    """GUID (changes with the model) and SHA-256 (changes with the build) of an FMU."""
    path = Path(fmu)
    _, md = unpacked_fmu(path)
    return {"guid": md.guid, "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
            "file": path.name}


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def _execute(spec: SweepSpec, todo: list, store: RunStore, fmu: Path, *,
             engine: Engine, quiet: bool, chunk: int | None,
             on_chunk: Callable[[list], None] | None, stream: TextIO | None,
             stepper: str) -> dict:
    setup = SweepSetup.from_spec(spec, stepper)
    shipped = ship_controller_fmus(engine, (s.controller for _, s in setup.controllers))
    setup = dataclasses.replace(setup, controller_fmus=tuple(shipped.items()))
    handle = engine.register_fmu(fmu)
    threads = engine.threads()
    steps = sum(spec.t_end / p.dt for p in todo) / len(todo)
    size = chunk or chunk_size(len(todo), steps * STEP_COST, threads)
    bar = RunProgress(f"sweep {spec.name!r}", len(todo), quiet=quiet, stream=stream)
    chunks = split(todo, size)
    try:
        for _, rows in engine.stream(run_chunk, chunks, setup, handle,
                                     lost=lambda i, reason: lost_rows(setup, chunks[i], reason)):
            store.write(rows)
            # in the words of the result files: off-track, diverged, rejected, error
            bar.update(len(rows), collections.Counter(r["status"] for r in rows
                                                      if r["status"] != "ok"))
            if on_chunk is not None:
                on_chunk(rows)
    finally:
        bar.close()
    return {"threads": threads, "chunk_size": size, "scheduler": engine.describe()}


def _todo(spec: SweepSpec, store: RunStore) -> tuple[list, list]:
    """Every planned run, and those the store does not hold yet."""
    plan = plan_runs(spec)
    stored = store.run_ids()
    unknown = stored - {p.run_id for p in plan}
    if unknown:
        raise StoreError(f"{store.runs} holds {len(unknown)} run(s) of another spec")
    return plan, [p for p in plan if p.run_id not in stored]


def run_sweep(spec: SweepSpec, out: str | Path, *, workers: int = 2,
              scheduler: str | None = None, resume: bool = False, quiet: bool = False,
              chunk: int | None = None, fmu: str | Path | None = None,
              on_chunk: Callable[[list], None] | None = None,
              stream: TextIO | None = None, outputs: bool = True,
              engine: Engine | None = None, stepper: str = "auto") -> SweepOutcome:
    """Run a sweep into ``out``: ``runs/``, ``sweep.json``, ``spec.toml``, ``summary.json``.

    ``scara_cosim.report.sweep.write_sweep_report`` then draws ``report.html``; the
    command ``scara-cosim sweep run`` does both.

    Parameters
    ----------
    spec : SweepSpec
    out : path
        Output folder.
    workers : int
        Worker processes of the embedded LocalCluster (ignored with ``scheduler``).
    scheduler : str, optional
        Address of an existing Dask scheduler.
    resume : bool
        Continue the sweep in ``out``: stored run_ids are skipped; a changed spec is
        refused.
    quiet : bool
        No progress on stderr.
    chunk : int, optional
        Runs per task; sized from the run length and the worker count by default.
    fmu : path, optional
        The FMU; :func:`scara_cosim.fmi.build.fmu_path` by default.
    on_chunk : callable, optional
        Called with each chunk's rows after they are stored.
    stream : text stream, optional
        Where progress goes (stderr).
    outputs : bool
        Write ``summary.json`` (False: only the table and the manifest;
        :func:`write_outputs` makes it later).
    engine : Engine, optional
        An open engine to run on (``workers`` and ``scheduler`` are then unused; the
        engine stays open); by default the sweep opens its own.
    stepper : str
        Which step engine makes the steps (scara_cosim.sim.steppers.STEPPERS; each row says).

    Raises
    ------
    StoreError
        If ``out`` holds another sweep, or (``resume``) the spec or the model changed.
    EngineError
        If the cluster cannot be reached or a task fails for good.
    """
    wall = time.perf_counter()
    out = Path(out).absolute()  # see RunStore: the working directory can move
    out.mkdir(parents=True, exist_ok=True)
    fmu = resolve_fmu(fmu).absolute()
    manifest = open_manifest(out, spec, fmu_identity(fmu), resume)
    store = RunStore(out, spec)
    plan, todo = _todo(spec, store)
    planned = {p.run_id for p in plan}
    with contextlib.ExitStack() as stack:
        # reach the cluster before writing anything: a scheduler that cannot be reached
        # leaves no sweep behind that would then need --resume
        running = engine
        if todo and running is None:
            running = stack.enter_context(Engine(workers, scheduler))
        manifest["created"] = manifest.get("created") or _now()
        if spec.source:
            (out / SPEC_COPY).write_text(spec.source, encoding="utf-8")
        write_json(out / MANIFEST, manifest)
        session = {"started": _now(), "runs": len(todo)}
        if todo:
            session.update(_execute(spec, todo, store, fmu, engine=running, quiet=quiet,
                                    chunk=chunk, on_chunk=on_chunk, stream=stream, stepper=stepper))
    final = store.run_ids()
    if final != planned:
        raise EngineError(f"{len(planned - final)} run(s) missing after the sweep")
    session.update(finished=_now(), wall_time=time.perf_counter() - wall)
    manifest.update(status="complete", updated=_now(), last_session=session)
    write_json(out / MANIFEST, manifest)
    summary, files = write_outputs(out, spec) if outputs else ({}, {})
    return SweepOutcome(out=out, runs=len(plan), ran=len(todo), skipped=len(plan) - len(todo),
                        wall_time=time.perf_counter() - wall, summary=summary, files=files)


def write_outputs(out: Path, spec: SweepSpec) -> tuple[dict, dict]:
    """``summary.json`` from the stored table (the report layer draws ``report.html``)."""
    summary = summarize(read_runs(out), spec)
    return summary, {"summary": write_json(Path(out) / "summary.json", summary)}


def rerun(out: str | Path, run_id: str, fmu: str | Path | None = None,
          stepper: str = "auto") -> dict:
    """Run one stored row again in this process (noise and saturation included).

    Returns the new row, to compare with the stored one.

    Raises
    ------
    KeyError
        If the sweep in ``out`` has no run ``run_id``.
    """
    import json

    out = Path(out)
    data = json.loads((out / MANIFEST).read_text(encoding="utf-8"))
    quick = bool(data["spec"].get("quick"))
    spec = load_spec(out / SPEC_COPY, quick) if (out / SPEC_COPY).exists() else None
    if spec is None or spec.hash() != data["spec_hash"]:
        raise StoreError(f"{out / SPEC_COPY} is missing or not the spec of {out / MANIFEST}")
    points = {p.run_id: p for p in plan_runs(spec)}
    if run_id not in points:
        raise KeyError(f"the sweep in {out} has no run {run_id!r}")
    context = WorkerContext(resolve_fmu(fmu))
    try:
        return run_point(SweepSetup.from_spec(spec, stepper), points[run_id], context)
    finally:
        context.close()
