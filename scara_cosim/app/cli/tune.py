"""The ``scara-cosim tune`` command: arguments, checks before any run, exit codes."""

from __future__ import annotations

import argparse
from pathlib import Path

from scara_cosim.app.cli.arguments import add_cluster_flags, check_log_memory, count, writable_dir
from scara_cosim.app.cli.common import progress
from scara_cosim.app.output_folder import add_folder_flags, claim_folder

# register and handle are reached through program.COMMANDS, not through a face: every
# command module has the two, and they are no name a user imports.
__all__: list[str] = []


def register(sub) -> argparse.ArgumentParser:
    """Add ``tune`` to the sub-command set ``sub``."""
    tune = sub.add_parser("tune", help="tune every controller on the same budget (Optuna)",
                          description="Search each controller's gains of SPEC with Optuna, "
                                      "trials in batches on Dask; write DIR/tune.json and "
                                      "keep the study in DIR/study.db.")
    tune.add_argument("spec", metavar="SPEC.toml", help="the tuning spec (docs/tuning.md)")
    tune.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    tune.add_argument("--budget", type=count("--budget"), metavar="N",
                      help="trials per controller, instead of the spec's budget")
    add_cluster_flags(tune)
    add_folder_flags(tune, "continue the study in DIR: its finished trials are kept")
    tune.add_argument("--quiet", action="store_true",
                      help="print nothing (no progress lines on stderr either)")
    tune.set_defaults(func=handle)
    return tune


def handle(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """Run ``tune``; a bad spec or a folder holding another study exits 2 before any run."""
    from scara_cosim.tune import TuneError, TuneSpecError, load_tune_spec, run_tuning

    try:
        spec = load_tune_spec(args.spec)
    except TuneSpecError as exc:
        parser.error(str(exc))
    if spec.success is not None and args.scheduler is None:  # its sweep's runs, per worker
        sweep = spec.success[0]
        check_log_memory(parser, f"{args.spec}: constraints.success.spec's t_end = "
                         f"{sweep.t_end:g} with dt = {min(sweep.dts):g}", sweep.t_end,
                         min(sweep.dts), args.workers)
    args.out = writable_dir(parser, args.out)
    folder = claim_folder(parser, args, "tune", check_arguments=False)
    folder.note = lambda: "the finished trials are stored in study.db"
    try:
        data = run_tuning(spec, args.out, workers=args.workers, scheduler=args.scheduler,
                          resume=args.resume, budget=args.budget,
                          fmu=getattr(args, "fmu", None),
                          progress=lambda label, unit="runs": progress(args, label, unit))
    except (TuneSpecError, TuneError) as exc:
        parser.error(str(exc))
    folder.complete()
    if not args.quiet:
        _print_best(data, args.out)
    return 0


def _print_best(data: dict, out: Path) -> None:
    """Each controller's trials and best objective, then the command that reruns it."""
    from scara_cosim.app.cli.tables import figure, print_table
    from scara_cosim.tune.rerun import rerun_line

    found = data["controllers"]
    print_table(("controller", "trials", f"best {data['objective']}", "trial"),
                [(key, str(len(f["trials"])),
                  figure(None if f["best"] is None else f["best"]["value"], missing="none feasible"),
                  "-" if f["best"] is None else str(f["best"]["number"]))
                 for key, f in found.items()])
    for key, f in found.items():
        if f["best"] is not None:
            print(f"rerun {key}'s best: {rerun_line(f['best']['rerun'])}")
    # what such a rerun does not reproduce (docs/cli.md#tune)
    if data.get("tau") is not None and any(f["best"] for f in found.values()):
        print(f"(the reruns are unclipped: the spec's torque limits {data['tau']} N.m are no "
              "option of run)")
    if data["objective"] in ("median_ise", "surface") and any(f["best"] for f in found.values()):
        print(f"(objective {data['objective']}: a rerun's ISE is not the trial's objective)")
    print(f"wrote {out / 'tune.json'}, {out / 'report.html'}")
