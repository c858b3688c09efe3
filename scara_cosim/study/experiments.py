"""The paper's experiments 1 (nominal) and 2 (FP on the plant from mid-run): lengths and runs."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from types import MappingProxyType

from scara_cosim.control.registry import (CONTROLLERS, controller_label, is_import_path,
                                          make_controller)
from scara_cosim.engine.cluster import Engine, engine_for
from scara_cosim.fmi.build import resolve_fmu
from scara_cosim.fmi.co_simulation import Plant
from scara_cosim.sim.master import DEFAULT_DT, DEFAULT_DIVERGENCE_BOUND, RunResult, simulate

from .paper import PAPER_FP_TOLERATED

__all__ = [
    "ALL_CONTROLLERS",
    "EXPERIMENTS",
    "QUICK_SCALE",
    "TOLERATED_ERROR",
    "ControllerSpec",
    "as_spec",
    "Experiment",
    "RunTask",
    "experiment",
    "default_fp",
    "run_task",
    "run_tasks",
    "task_fmu",
    "run_experiment",
    "results_as_dicts",
    "write_json",
    "write_logs",
]

#: Every registered controller, the paper's four first, then the variants.
ALL_CONTROLLERS = tuple(CONTROLLERS)
#: Length factor of ``--quick`` runs (pipeline checks, not comparable with the paper).
QUICK_SCALE = 0.1


@dataclasses.dataclass(frozen=True)
class Experiment:
    """Length and perturbation of one of the paper's experiments.

    Attributes
    ----------
    number : int
        1 or 2.
    t_end : float
        Run length in s.
    t_perturb : float or None
        When FP starts acting on the plant; None for no perturbation.
    """

    number: int
    t_end: float
    t_perturb: float | None


#: The paper's experiments at full length (docs/experiments.md): 1 runs 130 s without
#: perturbation, 2 runs 260 s with FP acting on the plant from 130 s. Everything that
#: names these lengths (the FP search, the command line, the report) reads them here.
EXPERIMENTS = MappingProxyType({1: Experiment(1, 130.0, None), 2: Experiment(2, 260.0, 130.0)})

#: Our default bound in m on the tracking-error norm after the perturbation for a run to
#: count as tolerated (docs/experiments.md); the paper states no criterion.
TOLERATED_ERROR = 0.1


def experiment(number: int, quick: bool = False) -> Experiment:
    """The paper's experiment ``number`` (:data:`EXPERIMENTS`), shortened if ``quick``.

    A quick experiment lasts :data:`QUICK_SCALE` times as long, perturbation time included.

    Raises
    ------
    ValueError
        For a number other than 1 or 2.
    """
    try:
        full = EXPERIMENTS[number]
    except (KeyError, TypeError):
        raise ValueError(f"experiment {number!r} does not exist; choose 1 or 2") from None
    scale = QUICK_SCALE if quick else 1.0
    return Experiment(full.number, full.t_end * scale,
                      None if full.t_perturb is None else full.t_perturb * scale)


@dataclasses.dataclass(frozen=True)
class ControllerSpec:
    """A controller of a study: a law with its gains, under its own result key.

    Attributes
    ----------
    key : str
        Name of the results (``"smcd-designed"``); the registry name for the paper's laws.
    controller : str
        Registry name of the law (``"smcd"``) or an import path ``package.module:ClassName``
        of a law of your own (resolved by :func:`scara_cosim.control.registry.resolve_controller`).
    gains : tuple of (name, value) pairs
        Constructor arguments; empty for the paper's values (or the class's defaults).
    label : str
        Human-readable name for tables and figures; when empty, the class's ``label`` or
        its class name.
    paper : bool
        True when this is one of the paper's controllers with the paper's values (it then
        has a row of the paper's to compare with).
    """

    key: str
    controller: str
    gains: tuple = ()
    label: str = ""
    paper: bool = False

    def __post_init__(self) -> None:
        # A name that does not resolve, or bad gains, fail here, early, in the parent.
        make_controller(self.controller, **dict(self.gains))
        if not self.label:
            object.__setattr__(self, "label", controller_label(self.controller))

    def build(self):
        """A fresh controller object."""
        return make_controller(self.controller, **dict(self.gains))

    def with_gains(self, **changes) -> ControllerSpec:
        """This spec with some gains replaced (no longer the paper's when any is given)."""
        gains = dict(self.gains)
        gains.update(changes)
        return dataclasses.replace(self, gains=tuple(gains.items()),
                                   paper=self.paper and not changes)


def as_spec(item: str | ControllerSpec) -> ControllerSpec:
    """A spec for a registry name (the paper's gains), an import path, or the spec itself.

    An import path ``package.module:ClassName`` is its own key, labelled by its class
    (:func:`scara_cosim.control.registry.controller_label`), and is not the paper's.
    """
    if isinstance(item, ControllerSpec):
        return item
    if is_import_path(item):
        return ControllerSpec(key=item, controller=item)
    return ControllerSpec(key=item, controller=item, label=item,
                          paper=item in PAPER_FP_TOLERATED)


def default_fp(controller: str) -> float:
    """The paper's tolerated FP for ``controller``.

    Variants of the SMCD, and laws given by import path, use the SMCD's (the largest the
    paper reports), so experiment 2 perturbs them too.
    """
    if is_import_path(controller):
        return PAPER_FP_TOLERATED["smcd"]
    base = controller.split("-")[0]
    return PAPER_FP_TOLERATED.get(controller, PAPER_FP_TOLERATED.get(base, 1.0))


@dataclasses.dataclass(frozen=True)
class RunTask:
    """Everything a worker process needs for one run (picklable).

    Attributes
    ----------
    controller : str
        Registry name or import path (a worker imports the module again).
    t_end, dt : float
        Run length and communication step in s.
    fp, t_perturb : float
        Plant perturbation.
    gains : mapping
        Controller constructor arguments.
    divergence_bound : float
        Divergence bound on the tracking-error norm in m.
    fmu : str or None
        FMU path, resolved once by the parent so that workers never build it; the engine
        sends the workers a copy of it (:func:`run_tasks`).
    q0 : tuple of 2 floats
        Initial joint angles (the arm at rest, stretched along x: docs/experiments.md).
    overrides : tuple of (name, value) pairs
        Other plant parameters (e.g. ``(("C21_s2", 0.0954),)``); the controllers keep the
        nominal model.
    loop : str
        Which loop makes the steps (:data:`scara_cosim.sim.master.LOOPS`).
    """

    controller: str
    t_end: float
    dt: float = DEFAULT_DT
    fp: float = 1.0
    t_perturb: float = 0.0
    gains: Mapping[str, object] = dataclasses.field(default_factory=dict)
    divergence_bound: float = DEFAULT_DIVERGENCE_BOUND
    fmu: str | None = None
    q0: tuple = (0.0, 0.0)
    overrides: tuple = ()
    loop: str = "auto"


def run_task(task: RunTask, plant: Plant | None = None) -> RunResult:
    """Run one task in this process; divergence is a result, not an exception.

    ``plant`` is an instance to reuse (it is re-initialised and left open); by default
    one is made on ``task.fmu`` and closed after the run. The result names the
    controller as the task does (an import path is recorded as given, so the run can be
    redone).
    """
    own = plant is None
    plant = Plant(task.fmu) if own else plant
    try:
        result = simulate(make_controller(task.controller, **dict(task.gains)), task.t_end,
                          task.dt, fp=task.fp, t_perturb=task.t_perturb, q0=task.q0,
                          divergence_bound=task.divergence_bound, plant=plant,
                          overrides=dict(task.overrides) or None, loop=task.loop)
    finally:
        if own:
            plant.close()
    return dataclasses.replace(result, controller=task.controller)


def _run_on_worker(task: RunTask, fmu) -> RunResult:
    """The engine's task: one run on the worker's plant, made from its own FMU copy."""
    return run_task(task, fmu.context().plant())


def task_fmu(fmus: Iterable[str | None]) -> str:
    """The one FMU of a batch of tasks (None entries: the project's default FMU).

    Raises
    ------
    ValueError
        If the tasks name more than one FMU.
    """
    named = {str(f) for f in fmus if f is not None}
    if len(named) > 1:
        raise ValueError(f"one batch runs one FMU, these tasks name {sorted(named)}")
    return named.pop() if named else str(resolve_fmu(None))


def run_tasks(tasks: Iterable[RunTask], workers: int = 2,
              progress: Callable[[int, int], None] | None = None, *,
              engine: Engine | None = None, scheduler: str | None = None) -> list[RunResult]:
    """Run independent tasks on the engine (docs/sweep.md: the engine).

    Parameters
    ----------
    tasks : iterable of RunTask
        They share one FMU (their ``fmu``, or the project's); the workers run their own
        copy of it, and each reuses its plant instance from run to run.
    workers : int
        Processes of the local cluster; 1 runs everything in this process.
    progress : callable, optional
        ``progress(done, total)`` as each run ends.
    engine : Engine, optional
        An open engine to use (and leave open); ``workers`` and ``scheduler`` are then
        unused.
    scheduler : str, optional
        Address of a running Dask scheduler to send the runs to.

    Returns
    -------
    list of RunResult
        In the order of ``tasks``.
    """
    tasks = list(tasks)
    fmu = task_fmu(t.fmu for t in tasks)
    with engine_for(engine, workers, scheduler, len(tasks)) as running:
        return running.map(_run_on_worker, tasks, running.register_fmu(fmu),
                           progress=progress)


def run_experiment(number: int, controllers: Iterable[str] = ALL_CONTROLLERS, *,
                   fp: float | Mapping[str, float] | None = None, quick: bool = False,
                   dt: float = DEFAULT_DT, workers: int = 2,
                   progress: Callable[[int, int], None] | None = None,
                   fmu: str | None = None, engine: Engine | None = None,
                   scheduler: str | None = None, loop: str = "auto") -> dict[str, RunResult]:
    """Run experiment 1 or 2 for each controller.

    Parameters
    ----------
    number : int
        1 (no perturbation) or 2 (FP from the middle of the run; the controllers keep the
        nominal model).
    controllers : iterable of str or ControllerSpec
        Registry names (the paper's gains), import paths ``package.module:ClassName`` (the
        class's defaults) or specs; results are keyed by spec key.
    fp : float or mapping, optional
        Experiment 2's FP, one for all or per key; default the paper's values.
    quick : bool
        Tenfold shorter runs.
    dt : float
        Communication step in s.
    workers : int
        Processes to use.
    progress : callable, optional
        ``progress(done, total)``.
    fmu : str, optional
        FMU path; :func:`scara_cosim.fmi.build.fmu_path` when omitted.
    engine, scheduler
        As :func:`run_tasks`.
    loop : str
        Which loop makes the steps (:data:`scara_cosim.sim.master.LOOPS`).

    Returns
    -------
    dict
        Controller name to :class:`RunResult`.
    """
    exp = experiment(number, quick)
    specs = [as_spec(c) for c in controllers]
    tasks = []
    for spec in specs:
        gains = dict(spec.gains)
        if exp.t_perturb is None:
            tasks.append(RunTask(spec.controller, exp.t_end, dt, gains=gains, fmu=fmu,
                                 loop=loop))
            continue
        if fp is None:
            value = default_fp(spec.controller)
        elif isinstance(fp, Mapping):
            value = fp.get(spec.key, default_fp(spec.controller))
        else:
            value = float(fp)
        tasks.append(RunTask(spec.controller, exp.t_end, dt, fp=value, t_perturb=exp.t_perturb,
                             gains=gains, fmu=fmu, loop=loop))
    results = run_tasks(tasks, workers, progress, engine=engine, scheduler=scheduler)
    return dict(zip([s.key for s in specs], results))


def results_as_dicts(results: Mapping[str, RunResult]) -> dict[str, dict]:
    """table1.json form of results: key to its run-result mapping (docs/result-files.md)."""
    return {name: res.to_dict() for name, res in results.items()}


def write_json(path: Path, data) -> Path:
    """Write a result file (numpy scalars become floats) and return its path."""
    path.write_text(json.dumps(data, indent=2, default=float) + "\n", encoding="utf-8")
    return path


def write_logs(results: Mapping[str, RunResult], folder: Path, prefix: str,
               every: int = 10) -> list[Path]:
    """Write each result's signal log as ``folder/<prefix>_<key>.csv``.

    ``every`` thins the samples (10 keeps 100 Hz from the 1 kHz runs) to keep files small.
    The ``:`` of an import-path key becomes ``-`` in the file name (no ``:`` in the file
    names of some systems).
    """
    folder.mkdir(parents=True, exist_ok=True)
    return [res.log.to_csv(folder / f"{prefix}_{name.replace(':', '-')}.csv", every=every)
            for name, res in results.items()]
