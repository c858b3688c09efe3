"""The whole reproduction: experiments 1 and 2, the FP search, probes, the uncertainty study, the analysis, the forensics, the report."""

from __future__ import annotations

import concurrent.futures
import dataclasses
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from scara_cosim.analysis.forensics import ROWS
from scara_cosim.analysis.poles.survey import run_analysis
from scara_cosim.analysis.forensics.engine_map import FORENSICS_MODULES
from scara_cosim.analysis.poles.tasks import ANALYSIS_MODULES, engine_task_mapper
from scara_cosim.engine import Engine
from scara_cosim.fmi import resolve_fmu
from scara_cosim.report import Drawer, plot_fp_search
from scara_cosim.sim import RunResult
from scara_cosim.sim.result_file import write_json
from scara_cosim.study import (ControllerSpec, ToleranceCriterion, experiment, results_as_dicts,
                               run_experiment, run_tasks, search_all, study_specs)
from scara_cosim.study.context import ProgressFactory, RunContext
from scara_cosim.study.experiments import study_gains
from scara_cosim.sim.result_file import gains_record
from scara_cosim.study.probe_runs import probes
from scara_cosim.study.robustness import FP_SEARCH_TOL
from scara_cosim.sim.fmu_controller import controller_for_run

from scara_cosim.app.reproduction.context import ReproductionContext
from scara_cosim.app.reproduction.outputs import write_experiment_outputs
from scara_cosim.app.reproduction.forensics import forensics_phase
from scara_cosim.app.output_folder import OutputFolder
from scara_cosim.app.reproduction.results import AnalysisResults, ForensicsResults, StudyResults
from scara_cosim.app.report_page.sections import write_report
from scara_cosim.app.reproduction.uncertainty import draw_uncertainty, run_uncertainty

__all__ = ["PHASES", "run_reproduction"]

#: A phase's value and its files (name to path), as it returns them and ``--resume`` keeps them.
Done = tuple[object, dict[str, Path]]
#: The form of what ``--resume`` keeps of a phase: a folder written by a version before the
#: typed phase results (a bare pair) runs the phase again rather than failing on it.
_KEPT_FORM = "typed phases"


def _steps(result: RunResult) -> int:
    return max(0, len(result.log.t) - 1)


#: The phases of a reproduction, in order (what an interrupted one reports, and resumes).
PHASES = ("experiment 1", "experiment 2", "FP search", "probes", "uncertainty", "analysis",
          "forensics", "report")


def _phase(ctx: ReproductionContext, name: str, run: Callable[[], Done]) -> Done:
    """Run one phase, or keep what an earlier run of it computed (``--resume``, when its
    files are whole)."""
    folder = ctx.folder
    kept = folder.kept(name) if folder is not None else None
    if isinstance(kept, tuple) and len(kept) == 3 and kept[0] == _KEPT_FORM:
        return kept[1], kept[2]
    value, files = run()
    if folder is not None:
        folder.done(name, files.values(), (_KEPT_FORM, value, files))
    return value, files


def _run_experiment(ctx: ReproductionContext, number: int, name: str
                    ) -> tuple[dict[str, RunResult], dict]:
    """Experiment 1 or 2: its results, ``<name>.json``, CSV logs and figures."""
    run = ctx.run
    results = run_experiment(number, ctx.specs, quick=ctx.quick, engine=run.engine,
                             fmu=run.fmu, progress=run.bar(f"experiment {number}"),
                             stepper=run.stepper)
    files = {name: write_json(ctx.out / f"{name}.json",
                              results_as_dicts(results, study_gains(ctx.specs),
                                               f"experiment{number}"))}
    files.update(write_experiment_outputs(number, results, ctx.out, ctx.quick, ctx.labels,
                                          ctx.drawer))
    return results, files


def _run_fp_search(ctx: ReproductionContext, tol: float, criterion: ToleranceCriterion
                   ) -> tuple[dict, dict]:
    """The largest tolerated FP per controller: robustness.json and its figure."""
    exp2, run = experiment(2, ctx.quick), ctx.run
    found = search_all(ctx.specs, engine=run.engine, tol=tol, fmu=run.fmu,
                       criterion=criterion, t_perturb=exp2.t_perturb, t_end=exp2.t_end,
                       progress=run.bar("FP search", "searches"), stepper=run.stepper)
    gains = study_gains(ctx.specs)
    files = {"robustness": write_json(ctx.out / "robustness.json",
                                      {k: {**s.to_dict(), "gains": gains[k]}
                                       for k, s in found.items()}),
             "fp_search": ctx.out / "fp_search.png"}
    ctx.drawer.submit(plot_fp_search, {k: s for k, s in found.items() if s.status == "ok"},
                      files["fp_search"], ctx.labels)
    return found, files


def _run_probes(ctx: ReproductionContext) -> tuple[dict, dict]:
    """The probe runs behind the "where we differ" entries: probes.json."""
    probe_list = probes(ctx.specs, ctx.quick, ctx.run.fmu)
    if not probe_list:
        return {}, {}
    tasks = [dataclasses.replace(p.task, stepper=ctx.run.stepper) for p in probe_list]
    results = run_tasks(tasks, progress=ctx.run.bar("probes"), engine=ctx.run.engine)
    found = {p.key: (p, r) for p, r in zip(probe_list, results)}
    return found, {"probes": write_json(ctx.out / "probes.json", {
        p.key: {"baseline": p.baseline, "what": p.what, **r.to_dict(),
                "gains": gains_record(controller_for_run(p.task.controller,
                                                         dict(p.task.gains))),
                "plant": dict(p.task.overrides)}
        for p, r in found.values()})}


def _run_uncertainty(ctx: ReproductionContext) -> tuple[object, dict]:
    """The shipped uncertainty sweep, in ``uncertainty/``, and its figures."""
    study = run_uncertainty(ctx.run, ctx.out, ctx.specs, ctx.quick, quiet=ctx.quiet)
    if study is None:
        return None, {}
    return study, {**study.files, **draw_uncertainty(study, ctx.out, ctx.drawer)}


def _run_analysis(ctx: ReproductionContext, searches: Mapping
                  ) -> tuple[AnalysisResults, dict]:
    """The linear analysis, its loops as tasks on the engine: poles.json, analysis.md and
    its figures."""
    run = ctx.run
    # a progress line per wave of tasks (poles, limits, check runs), not "1/1 parts" at the end
    data = run_analysis(ctx.out, quick=ctx.quick, controllers=ctx.specs,
                          robustness=searches, fmu=run.fmu,
                          mapper=engine_task_mapper(run.engine, run.fmu, run.progress),
                          drawer=ctx.drawer, stepper=run.stepper)
    files = {f"analysis_{k}": Path(v) for k, v in data.get("files", {}).items()}
    return AnalysisResults(poles=data, files=files), files


def _uncertainty_beside_analysis(ctx: ReproductionContext, searches: Mapping
                                 ) -> tuple[Done, Done]:
    """The shipped uncertainty sweep and the linear analysis, both on the cluster at once.

    Each waits on its own tasks (the sweep on a thread of its own), so the workers take
    the tasks of both as they come and none waits for the other's last ones. In process
    (one worker) the two run one after the other.
    """
    def sweep():
        return _run_uncertainty(ctx)

    def analysis():
        return _run_analysis(ctx, searches)

    engine = ctx.run.engine
    if engine.in_process:
        return _phase(ctx, "uncertainty", sweep), _phase(ctx, "analysis", analysis)
    side = concurrent.futures.ThreadPoolExecutor(1, "uncertainty")
    try:
        future = side.submit(_phase, ctx, "uncertainty", sweep)
        analysed = _phase(ctx, "analysis", analysis)
        return future.result(), analysed
    except KeyboardInterrupt:
        engine.stop()  # Ctrl-C: the sweep's thread ends with its cancelled tasks
        raise
    finally:
        side.shutdown(wait=True)


def _run_forensics(ctx: ReproductionContext) -> tuple[ForensicsResults, dict]:
    """The hypotheses about the paper's rows in the study: forensics.json and its figure."""
    rows = tuple(s.key for s in ctx.specs if s.paper and s.key in ROWS)
    if not rows:
        return ForensicsResults(), {}
    data, files = forensics_phase(ctx.run, ctx.out, rows=rows, quick=ctx.quick,
                                  drawer=ctx.drawer)
    return ForensicsResults(data), files


def _run_phases(ctx: ReproductionContext, tol: float, criterion: ToleranceCriterion
                ) -> dict[str, Done]:
    """Every phase before the report, in order (:data:`PHASES`), each kept or run: phase
    name to what it returned."""
    done = {"experiment 1": _phase(ctx, "experiment 1",
                                   lambda: _run_experiment(ctx, 1, "table1")),
            "experiment 2": _phase(ctx, "experiment 2",
                                   lambda: _run_experiment(ctx, 2, "experiment2"))}
    done["FP search"] = _phase(ctx, "FP search", lambda: _run_fp_search(ctx, tol, criterion))
    # a search that did not end is in robustness.json and the report's text, not the tables
    searches = {k: s for k, s in done["FP search"][0].items() if s.status == "ok"}
    done["probes"] = _phase(ctx, "probes", lambda: _run_probes(ctx))
    done["uncertainty"], done["analysis"] = _uncertainty_beside_analysis(ctx, searches)
    done["forensics"] = _phase(ctx, "forensics", lambda: _run_forensics(ctx))
    return done


def _count_steps(table1: Mapping, experiment2: Mapping, searches: Mapping, probe_results: Mapping,
                 uncertainty, analysis: AnalysisResults) -> int:
    """Co-simulation steps of the whole reproduction, each snapshot counted once."""
    return (sum(_steps(r) for r in table1.values())
            + sum(_steps(r) for r in experiment2.values())
            + sum(s.steps_simulated for s in searches.values())
            + sum(_steps(r) for _, r in probe_results.values())
            + (uncertainty.steps if uncertainty is not None else 0)
            + analysis.check_steps)


def _assemble(ctx: ReproductionContext, done: Mapping[str, Done], tuned: dict | None,
              wall_time: float) -> StudyResults:
    """The record of the whole reproduction, made once from what the phases returned."""
    values = {name: value for name, (value, _) in done.items()}
    found = values["FP search"]
    searches = {k: s for k, s in found.items() if s.status == "ok"}
    files: dict[str, Path] = {}
    for name in PHASES[:-1]:  # in the phases' order, as each phase wrote them
        files.update(done[name][1])
    steps = _count_steps(values["experiment 1"], values["experiment 2"], searches,
                         values["probes"], values["uncertainty"], values["analysis"])
    return StudyResults(
        out=ctx.out, quick=ctx.quick, specs=ctx.specs, stepper=ctx.run.stepper,
        table1=values["experiment 1"], experiment2=values["experiment 2"],
        searches=searches,
        failed_searches={k: s.reason for k, s in found.items() if s.status != "ok"},
        probe_results=values["probes"], uncertainty=values["uncertainty"],
        analysis=values["analysis"], forensics=values["forensics"], tuned=tuned,
        wall_time=wall_time, steps=steps, files=files)


def _load_compiled_loop(stepper: str, fmu: str) -> tuple[float, int]:
    """Load (or on a fresh install compile) numba's loop and laws once, up front:
    (seconds, functions compiled anew)."""
    if stepper == "python":
        return 0.0, 0
    from scara_cosim.sim.compiled import warm_up

    return warm_up(fmu)


def run_reproduction(out: Path, *, quick: bool = False, workers: int = 2,
                     scheduler: str | None = None,
                     specs: Sequence[ControllerSpec] | None = None,
                     tol: float = FP_SEARCH_TOL, criterion: ToleranceCriterion | None = None,
                     fmu: str | None = None, progress: ProgressFactory | None = None,
                     quiet: bool = False, docs: Path | None = None, stepper: str = "auto",
                     tuned: dict | None = None,
                     folder: OutputFolder | None = None) -> StudyResults:
    """Run the study and write every result file, figure and the report into ``out``.

    Each result file is written as soon as its phase ends, so an interruption keeps what
    was computed. Every phase gets one :class:`ReproductionContext`, made here; each
    returns what it computed, and the :class:`StudyResults` are assembled from them once.
    The runs go to one engine shared by every phase: a local Dask cluster of ``workers``
    processes (this process alone for 1), or the cluster at ``scheduler``.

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
        The step engine of every run (:data:`scara_cosim.sim.steppers.STEPPERS`).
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
    docs = None if docs is None else Path(docs).absolute()
    fmu = str(resolve_fmu(fmu))
    numba_time, compiled_anew = _load_compiled_loop(stepper, fmu)
    if folder is not None:
        folder.start()
    with Engine.for_batch(workers, scheduler,
                          preload=(*ANALYSIS_MODULES, *FORENSICS_MODULES)) as engine, \
            Drawer(background=not engine.in_process) as drawer:
        # absolute: fmpy moves the working directory for a moment whenever a thread of
        # this process loads an FMU, and the uncertainty sweep writes beside the analysis;
        # the sweep draws its own progress line (runs and failures), shown when asked for
        ctx = ReproductionContext(
            run=RunContext.create(engine, fmu=fmu, stepper=stepper, progress=progress),
            out=Path(out).absolute(), quick=quick, drawer=drawer, folder=folder,
            specs=tuple(study_specs() if specs is None else specs),
            quiet=quiet or progress is None)
        done = _run_phases(ctx, tol, criterion or ToleranceCriterion())
    rep = _assemble(ctx, done, tuned, time.perf_counter() - wall)
    rep = dataclasses.replace(rep, files={**rep.files, **write_report(rep, docs)})
    if folder is not None:
        folder.done("report", [rep.out / "report.md", rep.out / "report.html"])
        folder.complete()
    if not quiet:
        _print_summary(rep, time.perf_counter() - wall, numba_time, compiled_anew)
    return rep


def _print_summary(rep: StudyResults, wall_time: float, numba_time: float,
                   compiled_anew: int) -> None:
    """Where the report went, the wall time (the report's writing included) and steps,
    and what loading numba cost."""
    print(f"wrote the report {rep.out / 'report.html'} (and report.md) with "
          f"{len(rep.files)} files in {rep.out}", file=sys.stderr)
    print(f"wall time {wall_time:.1f} s; {rep.steps} co-simulation steps, "
          f"{rep.steps / wall_time:,.0f} steps/s")
    if numba_time:
        how = (f"compiling {compiled_anew} functions (numba's cache beside the sources "
               "was empty or stale; later runs load them)" if compiled_anew
               else "loading it from numba's cache")
        print(f"the compiled loop: {how} took {numba_time:.1f} s in this process "
              f"({numba_time / wall_time:.1%} of the wall time)")
