"""The whole reproduction: experiments 1 and 2, the FP search, probes, the analysis, the report."""

from __future__ import annotations

import dataclasses
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from .experiments import (ControllerSpec, experiment, results_as_dicts, run_experiment,
                          run_tasks, write_json, write_logs)
from .figures import plot_errors, plot_fp_search, plot_tracking
from .master import RunResult
from .robustness import FpSearchResult, ToleranceCriterion, search_all
from .study import Probe, probes, study_specs

__all__ = ["Reproduction", "write_experiment_outputs", "run_reproduction"]

ProgressFactory = Callable[[str], Callable[[int, int], None] | None]


@dataclasses.dataclass
class Reproduction:
    """Everything one ``reproduce`` computed, for the report.

    Attributes
    ----------
    out : Path
        Output folder.
    quick : bool
        Tenfold shorter runs.
    specs : tuple of ControllerSpec
        The controllers, in report order.
    table1, experiment2 : dict
        Key to :class:`RunResult` of experiments 1 and 2.
    searches : dict
        Key to :class:`FpSearchResult`.
    probe_results : dict
        Probe key to ``(Probe, RunResult)``.
    analysis : dict
        What :func:`analysis.report.write_analysis` returned (poles.json content).
    wall_time : float
        Seconds for the whole reproduction.
    steps : int
        Co-simulation steps simulated (snapshots counted once).
    files : dict
        Name to path of every file written.
    """

    out: Path
    quick: bool
    specs: tuple[ControllerSpec, ...]
    table1: dict[str, RunResult] = dataclasses.field(default_factory=dict)
    experiment2: dict[str, RunResult] = dataclasses.field(default_factory=dict)
    searches: dict[str, FpSearchResult] = dataclasses.field(default_factory=dict)
    probe_results: dict[str, tuple[Probe, RunResult]] = dataclasses.field(default_factory=dict)
    analysis: dict = dataclasses.field(default_factory=dict)
    wall_time: float = 0.0
    steps: int = 0
    files: dict[str, Path] = dataclasses.field(default_factory=dict)

    @property
    def labels(self) -> dict[str, str]:
        return {s.key: s.label for s in self.specs}


def write_experiment_outputs(number: int, results: Mapping[str, RunResult], out: Path,
                             quick: bool, labels: Mapping[str, str] | None = None) -> dict:
    """CSV logs and the paper-like figures of one experiment; returns name to path."""
    exp = experiment(number, quick)
    files = {f"csv_{number}_{k}": p for k, p in
             zip(results, write_logs(results, out, f"experiment{number}"))}
    fig = (3, 4) if number == 1 else (5, 6)
    suffix = "" if number == 1 else "_perturbed"
    what = "without" if number == 1 else "with"
    files[f"fig{fig[0]}"] = plot_tracking(results, out / f"fig{fig[0]}_tracking{suffix}.png",
                                          f"Trajectories {what} perturbation", labels)
    files[f"fig{fig[1]}"] = plot_errors(results, out / f"fig{fig[1]}_errors{suffix}.png",
                                        f"Position errors {what} perturbation",
                                        t_perturb=exp.t_perturb, labels=labels)
    return files


def _steps(result: RunResult) -> int:
    return max(0, len(result.log.t) - 1)


def run_reproduction(out: Path, *, quick: bool = False, workers: int = 2,
                     specs: Sequence[ControllerSpec] | None = None, tol: float = 0.5,
                     criterion: ToleranceCriterion | None = None, fmu: str | None = None,
                     progress: ProgressFactory | None = None,
                     quiet: bool = False, docs: Path | None = None) -> Reproduction:
    """Run the study and write every result file, figure and the report into ``out``.

    Each result file is written as soon as its phase ends, so an interruption keeps what
    was computed. Independent runs use ``workers`` processes.

    Parameters
    ----------
    out : Path
        Output folder (must exist and be writable).
    quick : bool
        13 s / 26 s runs (perturbation at 13 s) and a coarser analysis.
    workers : int
        Processes for independent runs.
    specs : sequence of ControllerSpec, optional
        Default :func:`scara_cosim.study.study_specs`.
    tol : float
        Width of the final FP bracket.
    criterion : ToleranceCriterion, optional
        Default as docs/experiments.md (error norm below 0.1 m after the perturbation).
    fmu : str, optional
        FMU path.
    progress : callable, optional
        ``progress(label)`` returns a ``(done, total)`` callback for that phase.
    quiet : bool
        Print nothing.
    docs : Path, optional
        Also write the report's text and tables here (docs/results.md).

    Returns
    -------
    Reproduction
    """
    from analysis.report import write_analysis  # analysis builds on this package
    from .report import write_report

    wall = time.perf_counter()
    specs = tuple(study_specs() if specs is None else specs)
    labels = {s.key: s.label for s in specs}
    bar = progress or (lambda label: None)
    rep = Reproduction(out=Path(out), quick=quick, specs=specs)
    files = rep.files

    rep.table1 = run_experiment(1, specs, quick=quick, workers=workers, fmu=fmu,
                                progress=bar("experiment 1"))
    files["table1"] = write_json(out / "table1.json", results_as_dicts(rep.table1))
    files.update(write_experiment_outputs(1, rep.table1, out, quick, labels))

    rep.experiment2 = run_experiment(2, specs, quick=quick, workers=workers, fmu=fmu,
                                     progress=bar("experiment 2"))
    files["experiment2"] = write_json(out / "experiment2.json",
                                       results_as_dicts(rep.experiment2))
    files.update(write_experiment_outputs(2, rep.experiment2, out, quick, labels))

    exp2 = experiment(2, quick)
    rep.searches = search_all(specs, workers=workers, tol=tol, fmu=fmu,
                              criterion=criterion or ToleranceCriterion(),
                              t_perturb=exp2.t_perturb, t_end=exp2.t_end,
                              progress=bar("FP search"))
    files["robustness"] = write_json(out / "robustness.json",
                                      {k: s.to_dict() for k, s in rep.searches.items()})
    files["fp_search"] = plot_fp_search(rep.searches, out / "fp_search.png", labels)

    probe_list = probes(specs, quick, fmu)
    if probe_list:
        results = run_tasks([p.task for p in probe_list], workers, bar("probes"))
        rep.probe_results = {p.key: (p, r) for p, r in zip(probe_list, results)}
        files["probes"] = write_json(out / "probes.json", {
            p.key: {"baseline": p.baseline, "what": p.what, **r.to_dict()}
            for p, r in rep.probe_results.values()})

    tick = bar("analysis")
    rep.analysis = write_analysis(out, quick=quick, controllers=specs, robustness=rep.searches)
    if tick is not None:
        tick(1, 1)
    files.update({f"analysis_{k}": Path(v) for k, v in rep.analysis.get("files", {}).items()})

    rep.steps = (sum(_steps(r) for r in rep.table1.values())
                 + sum(_steps(r) for r in rep.experiment2.values())
                 + sum(s.steps_simulated for s in rep.searches.values())
                 + sum(_steps(r) for _, r in rep.probe_results.values()))
    rep.wall_time = time.perf_counter() - wall
    files.update(write_report(rep, docs))
    rep.wall_time = time.perf_counter() - wall
    if not quiet:
        print(f"wrote the report {out / 'report.html'} (and report.md) with "
              f"{len(files)} files in {out}", file=sys.stderr)
        print(f"wall time {rep.wall_time:.1f} s; {rep.steps} co-simulation steps, "
              f"{rep.steps / rep.wall_time:,.0f} steps/s")
    return rep
