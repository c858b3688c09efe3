"""The ``scara-cosim sweep run`` command: arguments, checks before any run, exit codes, the report."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from scara_cosim.app.cli.arguments import (add_engine_flags, check_log_memory, count, refuse_uncompiled,
                        writable_dir)
from scara_cosim.app.output_folder import add_folder_flags, claim_folder

# register and handle are reached through program.COMMANDS, not through a face: every
# command module has the two, and they are no name a user imports.
__all__: list[str] = []


def register(sub) -> argparse.ArgumentParser:
    """Add ``sweep run`` to the sub-command set ``sub``; returns the ``run`` parser."""
    sweep = sub.add_parser("sweep", help="Monte Carlo and grid sweeps on Dask",
                           description="Studies of many runs: a TOML spec (docs/sweep.md), "
                                       "run on a local Dask cluster or an existing one.")
    actions = sweep.add_subparsers(dest="sweep_command", required=True)
    run = actions.add_parser("run", help="run a sweep spec",
                             description="Run every run of SPEC that DIR does not hold yet; "
                                         "write DIR/runs/ (Parquet), DIR/sweep.json, "
                                         "DIR/summary.json and DIR/report.html.")
    run.add_argument("spec", metavar="SPEC.toml",
                     help="the sweep spec: a file, or the name of a study shipped with the "
                          "package (uncertainty: scara_cosim/studies/uncertainty.toml)")
    run.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    add_engine_flags(run)
    add_folder_flags(run, "continue the sweep in DIR: skip stored runs, refuse a changed spec")
    run.add_argument("--quiet", action="store_true", help="no progress on stderr")
    run.add_argument("--quick", action="store_true",
                     help="the spec's small variant: its [quick] values replace the top level's")
    run.add_argument("--chunk-size", type=count("--chunk-size"), default=None, metavar="N",
                     help="runs per Dask task (default: about 2 s of work per task)")
    run.set_defaults(sweep_parser=run)
    sweep.set_defaults(func=handle)
    return run


def handle(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """Run ``sweep run``; bad specs, folders and schedulers exit 2 before any run starts."""
    from scara_cosim.engine import ClusterLost, EngineError, TaskFailed
    from scara_cosim.report import write_sweep_report
    from scara_cosim.sweep import SpecError, StoreError, find_spec, load_spec, run_sweep

    parser = getattr(args, "sweep_parser", parser)
    try:
        spec = load_spec(find_spec(args.spec), args.quick)
    except SpecError as exc:
        parser.error(str(exc))
    if args.scheduler is None:  # a remote cluster's memory is its own
        dt = min(spec.dts)
        check_log_memory(parser, f"{args.spec}: t_end = {spec.t_end:g} with dt = {dt:g}",
                         spec.t_end, dt, args.workers)
    args.out = writable_dir(parser, args.out)
    refuse_uncompiled(parser, args.stepper,
                      ((k, spec.controller_spec(k).build()) for k in spec.controllers))
    folder = claim_folder(parser, args, "sweep run", check_arguments=False)
    folder.note = lambda: _stored(args.out, spec)
    try:
        outcome = run_sweep(spec, args.out, workers=args.workers, scheduler=args.scheduler,
                            resume=args.resume, quiet=args.quiet, chunk=args.chunk_size,
                            fmu=getattr(args, "fmu", None), stepper=args.stepper)
    except (TaskFailed, ClusterLost) as exc:  # the finished runs are stored: --resume goes on
        print(f"scara-cosim: {exc} (the finished runs are kept: rerun with --resume)",
              file=sys.stderr)
        return 1
    except (StoreError, EngineError) as exc:
        parser.error(str(exc))
    write_sweep_report(args.out, outcome.summary, spec.canonical())
    folder.complete()
    for c in outcome.summary["controllers"]:
        lo, hi = c["wilson95"]
        med = c["ise"].get("median")
        print(f"{c['key']}: P(success) {c['p_success']:.3g} [{lo:.3g}, {hi:.3g}] over "
              f"{c['runs']} runs; median ISE {'-' if med is None else f'{med:.4g}'}")
    print(f"{outcome.ran} runs now, {outcome.skipped} already stored; wrote "
          f"{args.out / 'report.html'} in {outcome.wall_time:.1f} s", file=sys.stderr)
    return 0


def _stored(out: Path, spec) -> str:
    """How many of the sweep's runs its store holds (the line of an interrupted sweep)."""
    from scara_cosim.sweep import RunStore

    return f"{len(RunStore(out, spec).run_ids())} of {spec.n_runs} runs stored"
