"""What several commands share: their study flags, the progress line and the one-line reports of failures."""

from __future__ import annotations

import argparse
import sys

from scara_cosim.app.cli.arguments import add_engine_flags, positive, refuse_uncompiled
from scara_cosim.app.cli.assignments import controller_keys, keyed_gain
from scara_cosim.app.cli.maps import add_map_flag, study_maps
from scara_cosim.app.output_folder import add_folder_flags
from scara_cosim.study import study_specs
from scara_cosim.study.experiments import QUICK_SCALE, TOLERATED_ERROR
from scara_cosim.study.specs import study_labels

# The command modules import these from here; they are no part of a face.
__all__: list[str] = []

#: The help of every study command's ``--quick``.
QUICK_HELP = f"runs {round(1 / QUICK_SCALE)} times shorter"


def progress(args: argparse.Namespace, label: str, unit: str = "runs"):
    """The one progress line of every command (plain lines when stderr is no terminal)."""
    from scara_cosim.engine import RunProgress

    return RunProgress(label, quiet=args.quiet, unit=unit, failures=False)


def study_flags(p: argparse.ArgumentParser) -> None:
    """``--controllers`` and ``--gain KEY:NAME=VALUE`` of the study commands."""
    p.add_argument("--controllers", type=controller_keys, default=None, metavar="LIST",
                   help=f"comma-separated keys of the study (default all: "
                        f"{', '.join(study_labels())}), import paths "
                        "package.module:ClassName of controllers of your own, or paths of "
                        "controller FMUs (.fmu, docs/controller-fmus.md)")
    p.add_argument("--gain", type=keyed_gain, action="append", default=[],
                   metavar="KEY:NAME=VALUE",
                   help="change one controller's gain, e.g. pd:kp=60, pd:kp=60,30, "
                        "my_laws:JointPID:ki=5 or ctrl.fmu:kp1=60 (a controller FMU's "
                        "parameter) (repeatable); the row is then no longer the paper's")
    add_map_flag(p, keyed=True)


def tolerated_error_flag(p: argparse.ArgumentParser) -> None:
    """``--tolerated-error`` of the commands that search FP."""
    p.add_argument("--tolerated-error", type=positive("--tolerated-error"),
                   default=TOLERATED_ERROR,
                   help="error norm in m a tolerated run stays below "
                        f"(default {TOLERATED_ERROR:g})")


def common_flags(p: argparse.ArgumentParser) -> None:
    """``--quiet``, the engine's flags and the output folder's of the study commands."""
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    add_engine_flags(p, "; 1 runs everything in this process")
    add_folder_flags(p)


def study(parser, args):
    """The study's controller specs of ``--controllers`` and ``--gain``, or exit 2."""
    changes: dict[str, dict] = {}
    for key, name, value in args.gain:
        changes.setdefault(key, {})[name] = value
    maps = study_maps(parser, args, list(args.controllers or []))
    try:
        specs = study_specs(args.controllers, changes, maps)
    except ValueError as exc:
        parser.error(str(exc))
    refuse_uncompiled(parser, getattr(args, "stepper", "auto"), ((s.key, s.build()) for s in specs))
    return specs


def report_failures(what: str, failed: dict[str, str]) -> int:
    """1 and one line on stderr per controller whose ``what`` failed (``failed`` maps its
    key to the rest of the line); else 0. Everything that ended was written."""
    for key, why in failed.items():
        print(f"scara-cosim: the {what} of {key}{why}", file=sys.stderr)
    return 1 if failed else 0


def report_errors(results, debug: bool = False) -> int:
    """1 and one line on stderr per run whose controller raised (all were written), with
    where in its code it raised, after the traceback with ``debug`` (``--debug``); else 0."""
    failed = {n: r for n, r in results.items() if r.status == "error"}
    for n, r in failed.items():
        trace = getattr(r, "trace", "")  # a controller FMU's error has none
        if debug and trace:
            sys.stderr.write(trace)
        where = getattr(r, "raised_at", "")
        print(f"scara-cosim: {n}: {r.reason} at t={r.t_fail:.6g} s"
              + (f" ({where})" if where else ""), file=sys.stderr)
    return 1 if failed else 0
