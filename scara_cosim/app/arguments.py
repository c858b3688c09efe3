"""The arguments the sub-commands share (where and how runs go) and their checks before a run."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from scara_cosim.sim import LOOPS  # the CLI's parsers import the master anyway

__all__ = ["count", "positive", "add_engine_flags", "add_cluster_flags", "add_loop_flag",
           "refuse_uncompiled", "writable_dir", "writable_file"]


def writable_dir(parser: argparse.ArgumentParser, path: Path, flag: str = "--out") -> Path:
    """``path`` made absolute (fmpy moves the working directory while it loads an FMU,
    and results are written while other threads load), created and probed.

    A folder that cannot be written is the parser's error (one line, exit 2), before
    anything runs.
    """
    path = path.absolute()
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".scara-cosim-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        parser.error(f"{flag} {str(path)!r} is not a writable folder: {exc.strerror or exc}")
    return path


def writable_file(parser: argparse.ArgumentParser, flag: str, path: Path | None) -> None:
    """The parser's error unless ``path`` (when given) can be created or appended to.

    A file the probe creates is removed again: a command that does not end (Ctrl-C, a
    crash) leaves no empty result file behind.
    """
    if path is None:
        return
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        existed = path.exists()
        with open(path, "a"):
            pass
        if not existed:
            path.unlink()
    except OSError as exc:
        parser.error(f"{flag} {str(path)!r} cannot be written: {exc.strerror or exc}")


def _checked(flag: str, convert, kind: str, ok, need: str):
    """An argparse type: ``convert(text)`` must succeed (else "is not ``kind``") and
    satisfy ``ok`` (else "must be ``need``"), each error naming ``flag``."""
    def parse(text: str):
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} {text!r} is not {kind}") from None
        if not ok(value):
            raise argparse.ArgumentTypeError(f"{flag} {text!r} must be {need}")
        return value
    return parse


def count(flag: str):
    """An argparse type: an integer >= 1."""
    return _checked(flag, int, "an integer", lambda v: v >= 1, ">= 1")


def positive(flag: str):
    """An argparse type: a finite number > 0."""
    return _checked(flag, float, "a number", lambda v: math.isfinite(v) and v > 0.0,
                    "a finite number > 0")


def positive_list(flag: str):
    """An argparse type: one or more finite numbers > 0, separated by commas, as a tuple."""
    one = positive(flag)

    def parse(text: str) -> tuple[float, ...]:
        return tuple(one(part.strip()) for part in text.split(","))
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
    p.add_argument("--workers", type=count("--workers"), default=2, metavar="N",
                   help=f"worker processes of the local Dask cluster (default 2{one})")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing Dask scheduler, e.g. tcp://host:8786, instead of a "
                        "local cluster")


def add_loop_flag(p: argparse.ArgumentParser) -> None:
    """``--loop``: which loop makes a run's steps (docs/cli.md)."""
    p.add_argument("--loop", choices=LOOPS, default="auto",
                   help="compiled: numba's loop (controllers with a compiled law and "
                        "controller FMUs; the others are refused); python: the Python loop; "
                        "auto (default): compiled where it can and the run is long enough "
                        "to repay loading numba")


def refuse_uncompiled(parser: argparse.ArgumentParser, loop: str, controllers) -> None:
    """Exit 2 before any run when ``--loop compiled`` meets a law without a compiled form."""
    if loop != "compiled":
        return
    for key, controller in controllers:  # a controller FMU has a compiled loop of its own
        if controller.compiled_law() is None and controller.fmu_law() is None:
            parser.error(f"--loop compiled: controller {key!r} ({type(controller).__name__}) "
                         "has no compiled law; use --loop auto or python, or give it one "
                         "(docs/api.md, 'Your own controller, compiled')")
