"""The ``reproduce`` command: the whole study and its report, phase by phase in one folder."""

from __future__ import annotations

import argparse
from pathlib import Path

from scara_cosim.app.cli.arguments import fp_tolerance, read_tuned, writable_dir, writable_file
from scara_cosim.app.cli.common import (common_flags, progress, report_failures, study, study_flags,
                                        tolerated_error_flag)
from scara_cosim.app.output_folder import one_phase_folder
from scara_cosim.study import experiment
from scara_cosim.study.robustness import FP_SEARCH_TOL

# register and handle are reached through program.COMMANDS, not through a face: every
# command module has the two, and they are no name a user imports.
__all__: list[str] = []


def register(sub) -> None:
    """Add ``reproduce`` to the sub-command set ``sub``."""
    rep = sub.add_parser(
        "reproduce", help="everything: experiments, FP search, analysis, report",
        description="Experiment 1 and 2, the largest-tolerated-FP search, the probes behind "
                    "each difference from the paper, the linear analysis, and report.md / "
                    "report.html (self-contained) with every figure.")
    rep.add_argument("--out", type=Path, required=True, help="output folder")
    one, two = experiment(1, quick=True), experiment(2, quick=True)
    rep.add_argument("--quick", action="store_true",
                     help=f"{one.t_end:g} s / {two.t_end:g} s runs (perturbation at "
                          f"{two.t_perturb:g} s) and a coarser analysis: the whole pipeline "
                          "in a few minutes")
    rep.add_argument("--tol", type=fp_tolerance("--tol"), default=FP_SEARCH_TOL,
                     help=f"FP search tolerance (default {FP_SEARCH_TOL:g})")
    tolerated_error_flag(rep)
    study_flags(rep)
    rep.add_argument("--docs", type=Path, metavar="FILE",
                     help="also write the report's text and tables (no figures) to FILE, "
                          "e.g. docs/results.md")
    rep.add_argument("--tuned", type=Path, metavar="DIR",
                     help="the output folder of a `tune` study: its tune.json adds a fair "
                          "comparison section to the report (no tuning runs here)")
    common_flags(rep)
    rep.set_defaults(func=handle)


def handle(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """Run every phase of the reproduction; 1 when an FP search did not end."""
    from scara_cosim.study import ToleranceCriterion

    from scara_cosim.app.reproduction.phases import PHASES, run_reproduction

    out = writable_dir(parser, args.out)
    writable_file(parser, "--docs", args.docs)
    specs = study(parser, args)
    tuned = read_tuned(parser, args.tuned)
    folder = one_phase_folder(parser, args, "reproduce", phases=len(PHASES))
    if folder is None:
        return 0
    rep = run_reproduction(out, folder=folder, quick=args.quick, workers=args.workers,
                           scheduler=args.scheduler, specs=specs, tol=args.tol,
                           criterion=ToleranceCriterion(args.tolerated_error), fmu=args.fmu,
                           progress=lambda label, unit="runs": progress(args, label, unit),
                           quiet=args.quiet, docs=args.docs, stepper=args.stepper, tuned=tuned)
    # the report is written with every phase that ended; a search that did not is a failure
    return report_failures("FP search",
                           {k: f" failed: {w}" for k, w in rep.failed_searches.items()})
