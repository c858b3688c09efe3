"""The whole reproduction: experiments 1 and 2, the FP search, probes, the uncertainty study, the analysis, the forensics, the report."""

from __future__ import annotations

import concurrent.futures
import dataclasses
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from scara_cosim.analysis.forensics import ROWS
from scara_cosim.analysis import engine_mapper, write_analysis
from scara_cosim.engine import Engine
from scara_cosim.fmi import resolve_fmu
from scara_cosim.report import Drawer, plot_fp_search
from scara_cosim.sim import RunResult, write_json
from scara_cosim.study import (ControllerSpec, FP_SEARCH_TOL, ToleranceCriterion, experiment,
                               probes, results_as_dicts, run_experiment, run_tasks, search_all,
                               study_specs)

from scara_cosim.app.reproduction.outputs import write_experiment_outputs
from scara_cosim.app.reproduction.forensics import forensics_phase
from scara_cosim.app.output_folder import OutputFolder
from scara_cosim.app.reproduction.results import StudyResults
from scara_cosim.app.report_page.sections import write_report
from scara_cosim.app.reproduction.uncertainty import draw_uncertainty, run_uncertainty

__all__ = ["PHASES", "run_reproduction"]

#: ``progress(label, unit)`` returns a ``(done, total)`` callback for one phase, or None.
ProgressFactory = Callable[..., Callable[[int, int], None] | None]


def _steps(result: RunResult) -> int:
    return max(0, len(result.log.t) - 1)


def _no_progress(label: str, unit: str = "runs") -> None:
    return None


#: The phases of a reproduction, in order (what an interrupted one reports, and resumes).
PHASES = ("experiment 1", "experiment 2", "FP search", "probes", "uncertainty", "analysis",
          "forensics", "report")


def _phase(rep: StudyResults, folder: OutputFolder | None, name: str,
           run: Callable[[], tuple[object, dict]]):
    """Run one phase, or keep what an earlier run of it computed (``--resume``, when its
    files are whole); returns its value, its files go to ``rep.files``."""
    kept = folder.kept(name) if folder is not None else None
    if kept is not None:
        value, files = kept
    else:
        value, files = run()
        if folder is not None:
            folder.done(name, files.values(), (value, files))
    rep.files.update(files)
    return value


def _run_experiment(rep: StudyResults, number: int, name: str, engine: Engine,
                    fmu: str, bar: ProgressFactory, drawer: Drawer
                    ) -> tuple[dict[str, RunResult], dict]:
    """Experiment 1 or 2: its results, ``<name>.json``, CSV logs and figures."""
    results = run_experiment(number, rep.specs, quick=rep.quick, engine=engine, fmu=fmu,
                             progress=bar(f"experiment {number}"), stepper=rep.stepper)
    files = {name: write_json(rep.out / f"{name}.json", results_as_dicts(results))}
    files.update(write_experiment_outputs(number, results, rep.out, rep.quick, rep.labels,
                                          drawer))
    return results, files


def _run_fp_search(rep: StudyResults, engine: Engine, fmu: str, bar: ProgressFactory,
                   tol: float, criterion: ToleranceCriterion, drawer: Drawer
                   ) -> tuple[dict, dict]:
    """The largest tolerated FP per controller: robustness.json and its figure."""
    exp2 = experiment(2, rep.quick)
    found = search_all(rep.specs, engine=engine, tol=tol, fmu=fmu,
                       criterion=criterion, t_perturb=exp2.t_perturb, t_end=exp2.t_end,
                       progress=bar("FP search", "searches"), stepper=rep.stepper)
    files = {"robustness": write_json(rep.out / "robustness.json",
                                      {k: s.to_dict() for k, s in found.items()}),
             "fp_search": rep.out / "fp_search.png"}
    drawer.submit(plot_fp_search, {k: s for k, s in found.items() if s.status == "ok"},
                  files["fp_search"], rep.labels)
    return found, files


def _run_probes(rep: StudyResults, engine: Engine, fmu: str,
                bar: ProgressFactory) -> tuple[dict, dict]:
    """The probe runs behind the "where we differ" entries: probes.json."""
    probe_list = probes(rep.specs, rep.quick, fmu)
    if not probe_list:
        return {}, {}
    tasks = [dataclasses.replace(p.task, stepper=rep.stepper) for p in probe_list]
    results = run_tasks(tasks, progress=bar("probes"), engine=engine)
    found = {p.key: (p, r) for p, r in zip(probe_list, results)}
    return found, {"probes": write_json(rep.out / "probes.json", {
        p.key: {"baseline": p.baseline, "what": p.what, **r.to_dict()}
        for p, r in found.values()})}


def _run_uncertainty(rep: StudyResults, engine: Engine, fmu: str, quiet: bool,
                     drawer: Drawer) -> tuple[object, dict]:
    """The shipped uncertainty sweep, in ``uncertainty/``, and its figures."""
    study = run_uncertainty(rep.out, rep.specs, rep.quick, engine, quiet=quiet, fmu=fmu,
                            stepper=rep.stepper)
    if study is None:
        return None, {}
    return study, {**study.files, **draw_uncertainty(study, rep.out, drawer)}


def _uncertainty_beside_analysis(rep: StudyResults, folder: OutputFolder | None,
                                 engine: Engine, fmu: str, quiet: bool,
                                 bar: ProgressFactory, drawer: Drawer) -> None:
    """The shipped uncertainty sweep and the linear analysis, both on the cluster at once.

    Each waits on its own tasks (the sweep on a thread of its own), so the workers take
    the tasks of both as they come and none waits for the other's last ones. In process
    (one worker) the two run one after the other.
    """
    def sweep():
        return _run_uncertainty(rep, engine, fmu, quiet, drawer)

    def analysis():
        return _run_analysis(rep, engine, fmu, bar, drawer)

    if engine.in_process:
        rep.uncertainty = _phase(rep, folder, "uncertainty", sweep)
        rep.analysis = _phase(rep, folder, "analysis", analysis)
        return
    side = concurrent.futures.ThreadPoolExecutor(1, "uncertainty")
    try:
        future = side.submit(_phase, rep, folder, "uncertainty", sweep)
        rep.analysis = _phase(rep, folder, "analysis", analysis)
        rep.uncertainty = future.result()
    except KeyboardInterrupt:
        engine.stop()  # Ctrl-C: the sweep's thread ends with its cancelled tasks
        raise
    finally:
        side.shutdown(wait=True)


def _run_analysis(rep: StudyResults, engine: Engine, fmu: str, bar: ProgressFactory,
                  drawer: Drawer) -> tuple[dict, dict]:
    """The linear analysis, its loops as tasks on the engine: poles.json, analysis.md and
    its figures."""
    tick = bar("analysis", "parts")
    data = write_analysis(rep.out, quick=rep.quick, controllers=rep.specs,
                          robustness=rep.searches, fmu=fmu,
                          mapper=engine_mapper(engine, fmu), drawer=drawer, stepper=rep.stepper)
    if tick is not None:
        tick(1, 1)
    return data, {f"analysis_{k}": Path(v) for k, v in data.get("files", {}).items()}


def _run_forensics(rep: StudyResults, engine: Engine, fmu: str,
                   bar: ProgressFactory, drawer: Drawer) -> tuple[dict, dict]:
    """The hypotheses about the paper's rows in the study: forensics.json and its figure."""
    rows = tuple(s.key for s in rep.specs if s.paper and s.key in ROWS)
    if not rows:
        return {}, {}
    return forensics_phase(rep.out, engine, rows=rows, quick=rep.quick, fmu=fmu,
                           progress=bar, stepper=rep.stepper, drawer=drawer)


def _run_phases(rep: StudyResults, folder: OutputFolder | None, engine: Engine,
                drawer: Drawer, fmu: str, bar: ProgressFactory, tol: float,
                criterion: ToleranceCriterion, quiet: bool) -> None:
    """Every phase before the report, in order (:data:`PHASES`), each kept or run."""
    rep.table1 = _phase(rep, folder, "experiment 1", lambda: _run_experiment(
        rep, 1, "table1", engine, fmu, bar, drawer))
    rep.experiment2 = _phase(rep, folder, "experiment 2", lambda: _run_experiment(
        rep, 2, "experiment2", engine, fmu, bar, drawer))
    found = _phase(rep, folder, "FP search", lambda: _run_fp_search(
        rep, engine, fmu, bar, tol, criterion, drawer))
    # a search that did not end is in robustness.json and the report's text, not the tables
    rep.searches = {k: s for k, s in found.items() if s.status == "ok"}
    rep.failed_searches = {k: s.reason for k, s in found.items() if s.status != "ok"}
    rep.probe_results = _phase(rep, folder, "probes",
                               lambda: _run_probes(rep, engine, fmu, bar))
    _uncertainty_beside_analysis(rep, folder, engine, fmu, quiet, bar, drawer)
    rep.forensics = _phase(rep, folder, "forensics",
                           lambda: _run_forensics(rep, engine, fmu, bar, drawer))


def _count_steps(rep: StudyResults) -> int:
    """Co-simulation steps of the whole reproduction, each snapshot counted once."""
    return (sum(_steps(r) for r in rep.table1.values())
            + sum(_steps(r) for r in rep.experiment2.values())
            + sum(s.steps_simulated for s in rep.searches.values())
            + sum(_steps(r) for _, r in rep.probe_results.values())
            + (rep.uncertainty.steps if rep.uncertainty is not None else 0)
            + rep.analysis.get("sampled", {}).get("check_steps", 0))


def _load_compiled_loop(stepper: str, fmu: str) -> tuple[float, int]:
    """Load (or on a fresh install compile) numba's loop and laws once, up front:
    (seconds, functions compiled anew)."""
    if stepper == "python":
        return 0.0, 0
    from scara_cosim.sim import warm_up

    return warm_up(fmu)


def run_reproduction(out: Path, *, quick: bool = False, workers: int = 2,
                     scheduler: str | None = None, specs: Sequence[ControllerSpec] | None = None, tol: float = FP_SEARCH_TOL,
                     criterion: ToleranceCriterion | None = None, fmu: str | None = None,
                     progress: ProgressFactory | None = None,
                     quiet: bool = False, docs: Path | None = None,
                     stepper: str = "auto", tuned: dict | None = None,
                     folder: OutputFolder | None = None) -> StudyResults:
    """Run the study and write every result file, figure and the report into ``out``.

    Each result file is written as soon as its phase ends, so an interruption keeps what
    was computed. Independent runs go to one engine shared by every phase: a local Dask
    cluster of ``workers`` processes (this process alone for 1), or the cluster at
    ``scheduler``.

    Parameters
    ----------
    out : Path
        Output folder (must exist and be writable).
    quick : bool
        Tenfold shorter runs (:func:`scara_cosim.study.experiments.experiment`) and a
        coarser analysis.
    workers : int
        Worker processes of the local cluster.
    scheduler : str, optional
        Address of a running Dask scheduler to use instead.
    specs : sequence of ControllerSpec, optional
        Default :func:`scara_cosim.study.specs.study_specs`.
    tol : float
        Width of the final FP bracket.
    criterion : ToleranceCriterion, optional
        Default as docs/experiments.md (error norm below
        :data:`~scara_cosim.study.experiments.TOLERATED_ERROR` after the perturbation).
    fmu : str, optional
        FMU path.
    progress : callable, optional
        ``progress(label, unit)`` returns a ``(done, total)`` callback for that phase.
    quiet : bool
        Print nothing.
    docs : Path, optional
        Also write the report's text and tables here (docs/results.md).
    stepper : str
        Which step engine makes the steps of every run (:data:`scara_cosim.sim.steppers.STEPPERS`).
    tuned : dict, optional
        A tune.json's content with ``folder``: the report gains a "fair comparison".
    folder : OutputFolder, optional
        ``out`` claimed by the command: each phase's end is recorded there, and with
        ``--resume`` a phase whose files are whole is kept, not run again.

    Returns
    -------
    StudyResults
    """
    wall = time.perf_counter()
    specs = tuple(study_specs() if specs is None else specs)
    bar = progress or _no_progress
    # absolute paths: fmpy moves the working directory for a moment whenever a thread of
    # this process loads an FMU, and the uncertainty sweep writes beside the analysis
    rep = StudyResults(out=Path(out).absolute(), quick=quick, specs=specs, stepper=stepper,
                       tuned=tuned)
    docs = None if docs is None else Path(docs).absolute()
    fmu = str(resolve_fmu(fmu))
    numba_time, compiled_anew = _load_compiled_loop(stepper, fmu)
    if folder is not None:
        folder.start()
    with Engine.for_batch(workers, scheduler) as engine, \
            Drawer(background=not engine.in_process) as drawer:
        # the sweep draws its own progress line (runs and failures), shown when asked for
        _run_phases(rep, folder, engine, drawer, fmu, bar, tol,
                    criterion or ToleranceCriterion(), quiet or progress is None)
    rep.steps = _count_steps(rep)
    rep.wall_time = time.perf_counter() - wall
    rep.files.update(write_report(rep, docs))
    rep.wall_time = time.perf_counter() - wall
    if folder is not None:
        folder.done("report", [rep.out / "report.md", rep.out / "report.html"])
        folder.complete()
    if not quiet:
        _print_summary(rep, numba_time, compiled_anew)
    return rep


def _print_summary(rep: StudyResults, numba_time: float, compiled_anew: int) -> None:
    """Where the report went, the wall time and steps, and what loading numba cost."""
    print(f"wrote the report {rep.out / 'report.html'} (and report.md) with "
          f"{len(rep.files)} files in {rep.out}", file=sys.stderr)
    print(f"wall time {rep.wall_time:.1f} s; {rep.steps} co-simulation steps, "
          f"{rep.steps / rep.wall_time:,.0f} steps/s")
    if numba_time:
        how = (f"compiling {compiled_anew} functions (numba's cache beside the sources "
               "was empty or stale; later runs load them)" if compiled_anew
               else "loading it from numba's cache")
        print(f"the compiled loop: {how} took {numba_time:.1f} s in this process "
              f"({numba_time / rep.wall_time:.1%} of the wall time)")
