"""The ``scara-cosim`` program: its parser made of one module per command, ``main`` and the one-line answers to known failures."""

from __future__ import annotations

import argparse
import sys
import traceback
from collections.abc import Sequence

from scara_cosim.app.output_folder import CommandSession, answer_ctrl_c_while_loading

answer_ctrl_c_while_loading(__name__)  # before the imports below, a second or so
# Only what the parsers and main() name is imported here; each handler imports what it
# runs, so that one sub-command never pays for another's libraries (Dask, scipy,
# python-control, matplotlib, pandas: tests/test_startup.py checks that `run` and
# `--help` load none of them).
from scara_cosim.control import ControllerError
from scara_cosim.engine import ClusterLost, EngineError, TaskFailed
from scara_cosim.fmi import FmuBuildError, PlantError, fmu_path  # every run loads fmi

from scara_cosim.app.cli import (analyse, animate, compare, experiment, export,
                                 fmu_path as fmu_path_command, forensics, reproduce, robustness,
                                 run, sweep, tune)
from scara_cosim.app.cli.arguments import CliParser, own_usage

__all__ = ["COMMANDS", "main", "build_parser"]

#: The command modules in the order of ``--help``; each has ``register(subparsers)``, which
#: adds its parser with ``set_defaults(func=handle)``, and ``handle(parser, args) -> int``.
COMMANDS = (run, experiment, robustness, analyse, reproduce, sweep, tune, forensics,
            fmu_path_command, export, compare, animate)


def _version() -> str:
    """``scara_cosim.__version__`` (pyproject.toml reads it there too). The package root is
    loaded before any of its modules, so it is read, not imported: the root sits above
    every layer (docs/architecture.md) and no module imports it."""
    return sys.modules["scara_cosim"].__version__


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``scara-cosim`` (all sub-commands)."""
    parser = CliParser(
        prog="scara-cosim",
        description="Co-simulate the Bosch SR-800 SCARA FMU with the paper's controllers.")
    parser.add_argument("--version", action="version", version=f"scara-cosim {_version()}")
    parser.add_argument("--debug", action="store_true",
                        help="on a failure, the full traceback before its one line (a "
                             "controller of your own that raised: where in its code)")
    sub = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.register(sub)
    own_usage(parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code (2 for bad arguments, 1 for a plant that fails
    outside a run's own steps, e.g. at initialisation; 0 also for a diverged run)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    with CommandSession(standalone=argv is None) as session:
        # the FMU resolved (built if needed) once, not per worker; fmu-path may ask FMI 3.0
        try:
            args.fmu = str(fmu_path(fmi_version=getattr(args, "fmi", 2)))
        except FmuBuildError as exc:
            print(f"scara-cosim: {exc}", file=sys.stderr)
            return 2
        return _answer(parser, args)
    return session.code  # Ctrl-C: its one line is written


#: The failures :func:`_answer` says in one line.
_ANSWERED = (ControllerError, TaskFailed, ClusterLost, EngineError, PlantError, OSError)


def _dispatch(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """The sub-command's handler, its known failures each one line (after the traceback
    with ``--debug``)."""
    try:
        return args.func(args.usage_parser, args)
    except _ANSWERED:  # any other exception shows its traceback anyway
        if args.debug:
            traceback.print_exc()
        raise


def _answer(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """:func:`_dispatch`, each known failure answered with one line."""
    try:
        return _dispatch(parser, args)
    except ControllerError as exc:
        # Names are checked before any run starts; this is a worker process that could not
        # import a controller the parent could.
        parser.exit(2, f"{parser.prog}: error: {exc}\n")
    except (TaskFailed, ClusterLost) as exc:  # a task failed for good, or the cluster did
        print(f"scara-cosim: {exc}", file=sys.stderr)
        return 1
    except EngineError as exc:  # no cluster at --scheduler
        print(f"scara-cosim: {exc}", file=sys.stderr)
        return 2
    except PlantError as exc:  # e.g. an FP at which M is not positive definite at t = 0
        print(f"scara-cosim: the plant failed: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:  # a result file that could not be written (no space left, ...)
        print(f"scara-cosim: {exc.filename or 'a file'}: {exc.strerror or exc}",
              file=sys.stderr)
        return 1
