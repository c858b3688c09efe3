"""The ``experiment`` command: experiment 1 or 2 for every controller of the study."""

from __future__ import annotations

import argparse
from pathlib import Path

from scara_cosim.app.cli.arguments import positive, writable_dir
from scara_cosim.app.cli.common import (QUICK_HELP, common_flags, progress, report_errors, study,
                                        study_flags)
from scara_cosim.app.cli.log_variables import add_log_variables_flag, check_log_variables
from scara_cosim.app.output_folder import finish_phase, one_phase_folder
from scara_cosim.study import experiment

# register and handle are reached through program.COMMANDS, not through a face: every
# command module has the two, and they are no name a user imports.
__all__: list[str] = []


def register(sub) -> None:
    """Add ``experiment`` to the sub-command set ``sub``."""
    exp = sub.add_parser("experiment", help="experiment 1 or 2 for every controller")
    one, two = experiment(1), experiment(2)
    exp.add_argument("number", type=int, choices=(1, 2), help=f"1: {one.t_end:g} s nominal; "
                     f"2: {two.t_end:g} s, FP from {two.t_perturb:g} s")
    exp.add_argument("--fp", type=positive("--fp"), default=None,
                     help="experiment 2's FP for all controllers (default: the paper's "
                          "value per controller)")
    exp.add_argument("--out", type=Path, required=True, help="output folder")
    exp.add_argument("--quick", action="store_true", help=QUICK_HELP)
    study_flags(exp)
    add_log_variables_flag(exp)
    common_flags(exp)
    exp.set_defaults(func=handle)


def handle(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """Run the experiment; write its JSON, CSV logs and figures; print each run's status."""
    from scara_cosim.sim.result_file import write_json
    from scara_cosim.study import results_as_dicts, run_experiment
    from scara_cosim.study.experiments import study_gains

    from scara_cosim.app.reproduction.outputs import write_experiment_outputs  # matplotlib only when drawing

    out = writable_dir(parser, args.out)
    specs = study(parser, args)
    check_log_variables(parser, args.log_variables, [s.controller for s in specs])
    folder = one_phase_folder(parser, args, f"experiment {args.number}")
    if folder is None:
        return 0
    results = run_experiment(args.number, specs, fp=args.fp, quick=args.quick,
                             workers=args.workers, scheduler=args.scheduler, fmu=args.fmu,
                             progress=progress(args, f"experiment {args.number}"),
                             stepper=args.stepper, log_variables=args.log_variables)
    name = "table1.json" if args.number == 1 else "experiment2.json"
    files = write_experiment_outputs(args.number, results, out, args.quick,
                                     {s.key: s.label for s in specs})
    finish_phase(folder, [write_json(out / name, results_as_dicts(
        results, study_gains(specs), f"experiment{args.number}")),
                          *files.values()])
    _print_results(results)
    logs = sum(k.startswith("csv_") for k in files)
    print(f"wrote {out / name}, {logs} CSV logs and {len(files) - logs} figures in {out}")
    return report_errors(results, args.debug)


def _print_results(results) -> None:
    """One row per controller: its status and experiment's indexes (docs/cli.md)."""
    from scara_cosim.app.cli.tables import figure, print_table

    failed = any(r.t_fail is not None for r in results.values())
    rows = []
    for n, r in results.items():
        m = r.metrics
        indexes = [figure(None if m is None else getattr(m, k)) for k in
                   ("ise_x", "ise_y", "itse_x", "itse_y")]
        rows.append((n, r.status, *([figure(r.t_fail)] if failed else []), *indexes))
    print_table(("controller", "status", *(["failed at (s)"] if failed else []),
                 "ISE x (m^2 s)", "ISE y (m^2 s)", "ITSE x (m^2 s^2)", "ITSE y (m^2 s^2)"),
                rows)
