"""The ``analyse`` command: the sliding surface, the linearised and the sampled loops, their files."""

from __future__ import annotations

import argparse
from pathlib import Path

from scara_cosim.analysis.settings import FULL_SIZES, QUICK_SIZES
from scara_cosim.app.cli.arguments import (add_cluster_flags, check_log_memory, positive_list,
                                           read_robustness, writable_dir)
from scara_cosim.app.cli.common import progress, report_failures, study, study_flags
from scara_cosim.app.output_folder import add_folder_flags, finish_phase, one_phase_folder
from scara_cosim.sim import DEFAULT_DT
from scara_cosim.study import experiment

# register and handle are reached through program.COMMANDS, not through a face: every
# command module has the two, and they are no name a user imports.
__all__: list[str] = []


def register(sub) -> None:
    """Add ``analyse`` to the sub-command set ``sub``."""
    ana = sub.add_parser("analyse", help="sliding surface and linearised closed-loop poles",
                         description="python-control analysis: SMCD surface roots, "
                                     "frozen-time poles along the flower, poles against FP.")
    ana.add_argument("--out", type=Path, required=True, help="output folder")
    quick, full = QUICK_SIZES, FULL_SIZES
    ana.add_argument("--quick", action="store_true",
                     help=f"{quick['n_points']} points, {quick['n_fp']} FP values, tolerance "
                          f"{quick['tol']:g} (instead of {full['n_points']}, {full['n_fp']}, "
                          f"{full['tol']:g})")
    ana.add_argument("--robustness", type=Path, metavar="FILE",
                     help="robustness.json of a time-domain FP search, joined into the table")
    ana.add_argument("--dt", type=positive_list("--dt"), default=(DEFAULT_DT,),
                     metavar="DT[,DT...]",
                     help="sample times of the sampled-loop analysis, s: discrete poles and "
                          "margins at each; the first is the run's, for the margins against "
                          f"FP, the FP limit and the checks by runs (default {DEFAULT_DT:g})")
    study_flags(ana)
    add_cluster_flags(ana, "; 1 analyses every loop in this process")
    ana.add_argument("--quiet", action="store_true",
                     help="print nothing (no progress lines on stderr either)")
    add_folder_flags(ana)
    ana.set_defaults(func=handle)


def handle(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """Run the analysis on the engine; print the files written and what was left out."""
    from scara_cosim.analysis.poles.survey import run_analysis
    from scara_cosim.analysis.poles.tasks import ANALYSIS_MODULES, engine_task_mapper
    from scara_cosim.engine import Engine

    t_check = experiment(1, args.quick).t_end  # the check runs' length (docs/cli.md)
    check_log_memory(parser, f"--dt {args.dt[0]:g} (the check runs of {t_check:g} s)", t_check,
                     args.dt[0], args.workers)
    out = writable_dir(parser, args.out)
    rob = read_robustness(parser, args.robustness)
    specs = study(parser, args)
    folder = one_phase_folder(parser, args, "analyse")
    if folder is None:
        return 0
    with Engine.for_batch(args.workers, args.scheduler, preload=ANALYSIS_MODULES) as engine:
        data = run_analysis(out, quick=args.quick, controllers=specs, robustness=rob,
                              fmu=args.fmu, dts=args.dt,
                              mapper=engine_task_mapper(
                                  engine, args.fmu,
                                  lambda label, unit="runs": progress(args, label, unit)))
    finish_phase(folder, [out / name for name in data["files"].values()])
    if not args.quiet:
        print(f"wrote {', '.join(data['files'].values())}")
        for key, why in data["not_analysed"].items():
            print(f"left out of the linear analysis: {key}: {why}")
    # a loop whose analysis failed costs its own results; the others are written
    failed = {**data["failed"], **data["sampled"]["failed"]}
    return report_failures("analysis", {k: f" failed: {w}" for k, w in failed.items()})
