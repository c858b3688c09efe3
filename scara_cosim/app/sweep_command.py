"""The ``scara-cosim sweep run`` command: arguments, checks before any run, exit codes, the report."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from scara_cosim.sim.master import LOOPS  # the CLI's parsers import the master anyway

from .arguments import writable_dir

__all__ = ["add_engine_flags", "add_cluster_flags", "add_loop_flag", "add_sweep_parser",
           "refuse_uncompiled", "sweep_command"]


def _count(flag: str):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} {text!r} is not an integer") from None
        if value < 1:
            raise argparse.ArgumentTypeError(f"{flag} {text!r} must be >= 1")
        return value
    return parse


def add_engine_flags(p: argparse.ArgumentParser, one: str = "") -> None:
    """``--workers``, ``--scheduler`` and ``--loop``: where and how the runs of a command
    execute.

    ``one`` tells what ``--workers 1`` does when it differs from a cluster of one.
    """
    add_cluster_flags(p, one)
    add_loop_flag(p)


def add_cluster_flags(p: argparse.ArgumentParser, one: str = "") -> None:
    """``--workers`` and ``--scheduler``: where the tasks of a command execute."""
    p.add_argument("--workers", type=_count("--workers"), default=2, metavar="N",
                   help=f"worker processes of the local Dask cluster (default 2{one})")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing Dask scheduler, e.g. tcp://host:8786, instead of a "
                        "local cluster")


def add_loop_flag(p: argparse.ArgumentParser) -> None:
    """``--loop``: which loop makes a run's steps (docs/cli.md)."""
    p.add_argument("--loop", choices=LOOPS, default="auto",
                   help="compiled: numba's loop (controllers with a compiled law; the others "
                        "are refused); python: the Python loop; auto (default): compiled "
                        "where the controller has a compiled law and the run is long enough "
                        "to repay loading numba")


def refuse_uncompiled(parser: argparse.ArgumentParser, loop: str, controllers) -> None:
    """Exit 2 before any run when ``--loop compiled`` meets a law without a compiled form."""
    if loop != "compiled":
        return
    for key, controller in controllers:
        if controller.compiled_law() is None:
            parser.error(f"--loop compiled: controller {key!r} ({type(controller).__name__}) "
                         "has no compiled law; use --loop auto or python, or give it one "
                         "(docs/api.md, 'Your own controller, compiled')")


def add_sweep_parser(sub) -> argparse.ArgumentParser:
    """Add ``sweep run`` to the sub-command set ``sub``; returns the ``run`` parser."""
    sweep = sub.add_parser("sweep", help="Monte Carlo and grid sweeps on Dask",
                           description="Studies of many runs: a TOML spec (docs/sweep.md), "
                                       "run on a local Dask cluster or an existing one.")
    actions = sweep.add_subparsers(dest="sweep_command", required=True)
    run = actions.add_parser("run", help="run a sweep spec",
                             description="Run every run of SPEC that DIR does not hold yet; "
                                         "write DIR/runs/ (Parquet), DIR/sweep.json, "
                                         "DIR/summary.json and DIR/report.html.")
    run.add_argument("spec", type=Path, metavar="SPEC.toml", help="the sweep spec")
    run.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    add_engine_flags(run)
    run.add_argument("--resume", action="store_true",
                     help="continue the sweep in DIR: skip stored runs, refuse a changed spec")
    run.add_argument("--quiet", action="store_true", help="no progress on stderr")
    run.add_argument("--quick", action="store_true",
                     help="the spec's small variant: its [quick] values replace the top level's")
    run.add_argument("--chunk-size", type=_count("--chunk-size"), default=None, metavar="N",
                     help="runs per Dask task (default: about 2 s of work per task)")
    run.set_defaults(sweep_parser=run)
    return run


def sweep_command(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """Run ``sweep run``; bad specs, folders and schedulers exit 2 before any run starts."""
    from scara_cosim.engine.cluster import EngineError
    from scara_cosim.report.sweep import write_sweep_report
    from scara_cosim.sweep.runner import run_sweep
    from scara_cosim.sweep.spec import SpecError, load_spec
    from scara_cosim.sweep.store import StoreError

    parser = getattr(args, "sweep_parser", parser)
    try:
        spec = load_spec(args.spec, args.quick)
    except SpecError as exc:
        parser.error(str(exc))
    args.out = writable_dir(parser, args.out)
    refuse_uncompiled(parser, args.loop,
                      ((k, spec.controller_spec(k).build()) for k in spec.controllers))
    try:
        outcome = run_sweep(spec, args.out, workers=args.workers, scheduler=args.scheduler,
                            resume=args.resume, quiet=args.quiet, chunk=args.chunk_size,
                            fmu=getattr(args, "fmu", None), loop=args.loop)
    except (StoreError, EngineError) as exc:
        parser.error(str(exc))
    write_sweep_report(args.out, outcome.summary, spec.canonical())
    for c in outcome.summary["controllers"]:
        lo, hi = c["wilson95"]
        med = c["ise"].get("median")
        print(f"{c['key']}: P(success) {c['p_success']:.3g} [{lo:.3g}, {hi:.3g}] over "
              f"{c['runs']} runs; median ISE {'-' if med is None else f'{med:.4g}'}")
    print(f"{outcome.ran} runs now, {outcome.skipped} already stored; wrote "
          f"{args.out / 'report.html'} in {outcome.wall_time:.1f} s", file=sys.stderr)
    return 0
