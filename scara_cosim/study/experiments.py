"""The paper's experiments 1 (nominal) and 2 (FP on the plant from mid-run): lengths and runs."""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from types import MappingProxyType

from scara_cosim.control import CONTROLLERS, Controller, is_fmu_path, is_import_path
from scara_cosim.engine import Engine, engine_for
from scara_cosim.fmi import Plant, resolve_fmu
from scara_cosim.fmi.controller_fmu import controller_model_name
from scara_cosim.sim import DEFAULT_DIVERGENCE_BOUND, DEFAULT_DT, RunResult, SignalLog, simulate
from scara_cosim.sim.fmu_controller import controller_for_run
from scara_cosim.sim.result_file import gains_record

from .paper import PAPER_FP_TOLERATED
from .specs import as_spec

__all__ = [
    "ALL_CONTROLLERS",
    "EXPERIMENTS",
    "QUICK_SCALE",
    "TOLERATED_ERROR",
    "Experiment",
    "ExperimentRun",
    "experiment",
    "default_fp",
    "run_task",
    "lost_run",
    "run_tasks",
    "task_fmu",
    "ship_controller_fmus",
    "located_controller",
    "run_experiment",
    "results_as_dicts",
    "study_gains",
    "write_logs",
    "log_file_name",
    "log_file_names",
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

    See Also
    --------
    run_experiment : runs it for the study's controllers.
    EXPERIMENTS : both experiments at their full length.

    Examples
    --------
    >>> from scara_cosim.study import experiment
    >>> experiment(2)
    Experiment(number=2, t_end=260.0, t_perturb=130.0)
    >>> experiment(1, quick=True).t_end
    13.0
    """
    try:
        full = EXPERIMENTS[number]
    except (KeyError, TypeError):
        raise ValueError(f"experiment {number!r} does not exist; choose 1 or 2") from None
    scale = QUICK_SCALE if quick else 1.0
    return Experiment(full.number, full.t_end * scale,
                      None if full.t_perturb is None else full.t_perturb * scale)


def default_fp(controller: str) -> float:
    """The paper's tolerated FP for ``controller``.

    Variants of the SMCD, and laws given by import path or as a controller FMU, use the
    SMCD's (the largest the paper reports), so experiment 2 perturbs them too.
    """
    if is_import_path(controller) or is_fmu_path(controller):
        return PAPER_FP_TOLERATED["smcd"]
    base = controller.split("-")[0]
    return PAPER_FP_TOLERATED.get(controller, PAPER_FP_TOLERATED.get(base, 1.0))


@dataclasses.dataclass(frozen=True)
class ExperimentRun:
    """Everything a worker process needs for one run (picklable).

    Attributes
    ----------
    controller : str
        Registry name, import path (a worker imports the module again) or controller FMU
        (the engine sends the workers a copy, as of the plant FMU).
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
    stepper : str
        Which step engine makes the steps (:data:`scara_cosim.sim.steppers.STEPPERS`).
    variable_map : VariableMap or None
        A controller FMU's variable map (its spec's), parsed: it travels with the task.
    log_variables : tuple of str
        A controller FMU's variables the run logs (its signal log's columns
        ``controller.<name>``); none for a law.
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
    stepper: str = "auto"
    variable_map: object = None
    log_variables: tuple = ()


def run_task(task: ExperimentRun, plant: Plant | None = None,
             located: str | None = None,
             saturate: Callable[[Controller], Controller] | None = None) -> RunResult:
    """Run one task in this process; divergence is a result, not an exception.

    ``plant`` is an instance to reuse (it is re-initialised and left open); by default
    one is made on ``task.fmu`` and closed after the run. ``located`` is where this
    process has the controller FMU the task names, if it names one. ``saturate`` wraps
    the built law, as in :func:`~scara_cosim.study.robustness.search_fp`. The result names
    the controller as the task does (an import path is recorded as given, so the run can
    be redone).
    """
    own = plant is None
    plant = Plant(task.fmu) if own else plant
    try:
        law = controller_for_run(task.controller, task.gains, located, task.variable_map,
                                 task.log_variables)
        result = simulate(law if saturate is None else saturate(law), task.t_end,
                          task.dt, fp=task.fp, t_perturb=task.t_perturb, q0=task.q0,
                          divergence_bound=task.divergence_bound, plant=plant,
                          overrides=dict(task.overrides) or None, stepper=task.stepper)
    finally:
        if own:
            plant.close()
    return dataclasses.replace(result, controller=task.controller)


def lost_run(task: ExperimentRun, reason: str) -> RunResult:
    """The result of a run whose every worker died: status "error" at t = 0, nothing logged.

    A controller (or a plant) that ends the process it runs in would end the study with
    it; the engine tries the run on other workers, then this is its result, and the
    other runs go on.
    """
    return RunResult(controller=task.controller, t_end=task.t_end, dt=task.dt, status="error",
                     t_fail=0.0, reason=reason, log=SignalLog.empty(), metrics=None,
                     fp=task.fp, t_perturb=task.t_perturb)


def _run_on_worker(task: ExperimentRun, fmu, controller_fmus) -> RunResult:
    """The engine's task: one run on the worker's plant, made from its own FMU copy."""
    return run_task(task, fmu.context().plant(),
                    located_controller(controller_fmus, task.controller))


def ship_controller_fmus(engine: Engine, names: Iterable[str]) -> dict:
    """Send every controller FMU among ``names`` to where the engine runs tasks, as the
    plant FMU is sent (:meth:`~scara_cosim.engine.cluster.Engine.register_fmu`); the
    handles by name, for :func:`located_controller` in the tasks."""
    return {n: engine.register_fmu(n) for n in dict.fromkeys(names) if is_fmu_path(n)}


def located_controller(handles: Mapping, name: str) -> str | None:
    """Where the running process has the controller FMU ``name`` (its copy on a worker);
    None when ``name`` is not one."""
    handle = handles.get(name)
    return None if handle is None else handle.context().fmu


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


def run_tasks(tasks: Iterable[ExperimentRun], workers: int = 2,
              progress: Callable[[int, int], None] | None = None, *,
              engine: Engine | None = None, scheduler: str | None = None) -> list[RunResult]:
    """Run independent tasks on the engine (docs/sweep.md: the engine).

    Parameters
    ----------
    tasks : iterable of ExperimentRun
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

    See Also
    --------
    ExperimentRun : one run, as a worker receives it.
    run_experiment : the tasks of experiment 1 or 2 for many controllers.
    scara_cosim.engine.Engine : where the runs go.

    Examples
    --------
    >>> from scara_cosim.study import ExperimentRun, run_tasks
    >>> [result] = run_tasks([ExperimentRun("pd", 0.5)], workers=1)
    >>> result.controller, result.status, result.t_end
    ('pd', 'ok', 0.5)
    """
    tasks = list(tasks)
    fmu = task_fmu(t.fmu for t in tasks)
    with engine_for(engine, workers, scheduler, len(tasks)) as running:
        controller_fmus = ship_controller_fmus(running, (t.controller for t in tasks))
        return running.map(_run_on_worker, tasks, running.register_fmu(fmu), controller_fmus,
                           progress=progress, lost=lost_run)


def run_experiment(number: int, controllers: Iterable[str] = ALL_CONTROLLERS, *,
                   fp: float | Mapping[str, float] | None = None, quick: bool = False,
                   dt: float = DEFAULT_DT, workers: int = 2,
                   progress: Callable[[int, int], None] | None = None,
                   fmu: str | None = None, engine: Engine | None = None,
                   scheduler: str | None = None, stepper: str = "auto",
                   log_variables: Iterable[str] = ()) -> dict[str, RunResult]:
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
    stepper : str
        Which step engine makes the steps (:data:`scara_cosim.sim.steppers.STEPPERS`).
    log_variables : iterable of str
        Variables of every controller FMU among ``controllers`` that its run logs
        (:class:`~scara_cosim.sim.FmuController`); the laws log none.

    Returns
    -------
    dict
        Controller name to :class:`RunResult`.

    See Also
    --------
    experiment : the experiment's timing.
    run_tasks : runs of any length, as this function runs its own.
    scara_cosim.study.search_fp : the largest FP experiment 2 tolerates.

    Examples
    --------
    A quick experiment 1 is 13 s of simulated time per controller, longer than an example
    should run, so it is shown, not run here; :func:`run_tasks` runs shorter ones.

    >>> from scara_cosim.study import run_experiment
    >>> results = run_experiment(1, ["pd", "smcd"], quick=True)  # doctest: +SKIP
    >>> sorted(results), results["pd"].status  # doctest: +SKIP
    (['pd', 'smcd'], 'ok')
    """
    exp = experiment(number, quick)
    specs = [as_spec(c) for c in controllers]
    tasks = []
    logged = tuple(log_variables)
    for spec in specs:
        gains = dict(spec.gains)
        own = dict(stepper=stepper, log_variables=logged if is_fmu_path(spec.controller) else ())
        if exp.t_perturb is None:
            tasks.append(ExperimentRun(spec.controller, exp.t_end, dt, gains=gains, fmu=fmu,
                                       variable_map=spec.variable_map, **own))
            continue
        if fp is None:
            value = default_fp(spec.controller)
        elif isinstance(fp, Mapping):
            value = fp.get(spec.key, default_fp(spec.controller))
        else:
            value = float(fp)
        tasks.append(ExperimentRun(spec.controller, exp.t_end, dt, fp=value,
                                   t_perturb=exp.t_perturb, gains=gains, fmu=fmu,
                                   variable_map=spec.variable_map, **own))
    results = run_tasks(tasks, workers, progress, engine=engine, scheduler=scheduler)
    return dict(zip([s.key for s in specs], results))


def results_as_dicts(results: Mapping[str, RunResult],
                     gains: Mapping[str, dict] | None = None,
                     log_prefix: str | None = None) -> dict[str, dict]:
    """table1.json form of results: key to its run-result mapping (docs/result-files.md),
    with the key ``gains`` (:func:`gains_record`) of each run ``gains`` has, and with
    ``log_prefix`` the key ``log``: the name of the CSV signal log that
    :func:`write_logs` writes with that prefix (:func:`log_file_names`)."""
    gains = gains or {}
    logs = log_file_names(log_prefix, results) if log_prefix is not None else {}
    return {name: {**res.to_dict(), **({"gains": gains[name]} if name in gains else {}),
                   **({"log": logs[name]} if name in logs else {})}
            for name, res in results.items()}


def study_gains(specs: Iterable) -> dict[str, dict[str, object]]:
    """Each spec's key to the :func:`gains_record` of the controller it builds."""
    return {spec.key: gains_record(spec.build()) for spec in specs}


def write_logs(results: Mapping[str, RunResult], folder: Path, prefix: str,
               every: int = 10) -> list[Path]:
    """Write each result's signal log as ``folder/<prefix>_<name>.csv``, named as
    :func:`log_file_names` says.

    ``every`` thins the samples (10 keeps 100 Hz from the 1 kHz runs) to keep files small.
    """
    folder.mkdir(parents=True, exist_ok=True)
    names = log_file_names(prefix, results)
    return [res.log.to_csv(folder / names[key], every=every) for key, res in results.items()]


def _file_safe(text: str) -> str:
    """``text`` with each character that is not a letter, digit, ``.``, ``_`` or ``-`` as
    ``-``: the ``:`` of an import path is not allowed in the file names of some systems."""
    return re.sub(r"[^A-Za-z0-9._-]", "-", text)


def log_file_name(prefix: str, key: str) -> str:
    """The name of the log of a law's ``key``: ``<prefix>_<key>.csv``, each character of
    the key that is not a letter, digit, ``.``, ``_`` or ``-`` as ``-``; the name of
    folders written before controller FMUs were named by their model name."""
    return f"{prefix}_{_file_safe(key)}.csv"


def log_file_names(prefix: str, keys: Iterable[str]) -> dict[str, str]:
    """The CSV file name of each key's signal log, as :func:`write_logs` writes them.

    A law's log is ``<prefix>_<key>.csv`` (:func:`log_file_name`). A controller FMU's is
    named by its model name, not its path: ``<prefix>_<modelName>.csv``; when that name is
    taken (another FMU of the same model name, or a law's key), the FMU's gets the first
    free of ``-2``, ``-3``, ... in the order of ``keys``, so that every log has a file of
    its own. The laws' names never move.
    """
    keys = list(keys)
    names = {k: log_file_name(prefix, k) for k in keys if not is_fmu_path(k)}
    taken = set(names.values())
    for key in keys:
        if key in names:
            continue
        # its model name only: the interface check may need the FMU's variable map
        stem = f"{prefix}_{_file_safe(controller_model_name(key))}"
        name, number = f"{stem}.csv", 1
        while name in taken:
            number += 1
            name = f"{stem}-{number}.csv"
        names[key] = name
        taken.add(name)
    return {k: names[k] for k in keys}
