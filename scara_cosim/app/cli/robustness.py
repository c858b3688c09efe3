"""The ``robustness`` command: the largest tolerated FP of every controller of the study."""

from __future__ import annotations

import argparse
from pathlib import Path

from scara_cosim.app.cli.arguments import fp_tolerance, writable_dir
from scara_cosim.app.cli.common import (QUICK_HELP, common_flags, progress, report_failures, study,
                                        study_flags, tolerated_error_flag)
from scara_cosim.app.cli.tables import figure, print_table, wrote
from scara_cosim.app.output_folder import finish_phase, one_phase_folder
from scara_cosim.study import experiment
from scara_cosim.study.robustness import FP_SEARCH_TOL

# register and handle are reached through program.COMMANDS, not through a face: every
# command module has the two, and they are no name a user imports.
__all__: list[str] = []


def register(sub) -> None:
    """Add ``robustness`` to the sub-command set ``sub``."""
    rob = sub.add_parser("robustness", help="largest tolerated FP per controller")
    rob.add_argument("--out", type=Path, required=True, help="output folder")
    rob.add_argument("--tol", type=fp_tolerance("--tol"), default=FP_SEARCH_TOL,
                     help=f"bisection tolerance in FP (default {FP_SEARCH_TOL:g})")
    tolerated_error_flag(rob)
    rob.add_argument("--quick", action="store_true", help=QUICK_HELP)
    study_flags(rob)
    common_flags(rob)
    rob.set_defaults(func=handle)


def _search(args, controllers):
    from scara_cosim.study import ToleranceCriterion, search_all

    exp = experiment(2, args.quick)
    return search_all(controllers, workers=args.workers, scheduler=args.scheduler,
                      tol=args.tol, fmu=args.fmu,
                      criterion=ToleranceCriterion(args.tolerated_error),
                      t_perturb=exp.t_perturb, t_end=exp.t_end, stepper=args.stepper,
                      progress=progress(args, "FP search", "searches"))


def handle(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """Search FP for each controller; write robustness.json; print each tolerated FP."""
    from scara_cosim.sim.result_file import write_json
    from scara_cosim.study.experiments import study_gains

    out = writable_dir(parser, args.out)
    specs = study(parser, args)
    folder = one_phase_folder(parser, args, "robustness")
    if folder is None:
        return 0
    searches = _search(args, specs)
    # every search that ended is written, beside an entry for each one that did not
    gains = study_gains(specs)
    finish_phase(folder, [write_json(out / "robustness.json",
                                  {n: {**s.to_dict(), "gains": gains[n]}
                                   for n, s in searches.items()})])
    failed, rows = {}, []
    for n, s in searches.items():
        if s.status != "ok":
            failed[n] = f" failed: {s.reason}"
            continue
        rows.append(_row(n, s))
        # a run ended by the controller's own error (not a divergence) is a failure
        own = next((e.why for e in s.evaluations if e.status == "error"), None)
        if own is not None:
            failed[n] = f": {own}"
    if rows:
        print_table(("controller", "tolerated FP", "first failing FP", "paper's FP"), rows)
    wrote([out / "robustness.json"])
    return report_failures("FP search", failed)


def _row(key: str, s) -> tuple[str, str, str, str]:
    """One search's figures, each None said in words (docs/result-files.md#robustness)."""
    return (key, figure(s.fp_tolerated, missing="none (FP = 1 fails)"),
            figure(s.fp_failed, missing=f"none up to {figure(s.fp_range[1])}"),
            figure(s.paper_fp, missing="none (a variant or changed gains)"))
