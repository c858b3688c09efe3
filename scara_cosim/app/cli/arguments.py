"""The arguments the sub-commands share (where and how runs go) and their checks before a run."""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path

from scara_cosim.sim import STEPPERS  # the CLI's parsers import the master anyway

__all__ = ["count", "positive", "add_engine_flags", "add_cluster_flags", "add_stepper_flag",
           "refuse_uncompiled", "writable_dir", "writable_file", "check_log_memory",
           "available_memory", "LOG_BYTES_PER_STEP", "non_negative", "CliParser", "own_usage",
           "read_robustness", "read_tuned", "workers", "WORKER_BYTES", "fp_tolerance",
           "FP_TOL_MIN"]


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
    """The parser's error unless ``path`` (when given) can be written, creating nothing.

    Nothing is created here (a run that does not end leaves no empty file behind, and
    no folder): the file's folder, or its nearest existing ancestor, must be a writable
    folder, and ``path`` itself, when it exists, no folder and writable (a symlink, pipe
    or device is checked where it points: the writers write through it).
    """
    if path is None:
        return
    reason = _unwritable_file(Path(path))
    if reason:
        parser.error(f"{flag} {str(path)!r} cannot be written: {reason}")


def _unwritable_file(path: Path) -> str | None:
    """Why ``path`` cannot be written as a file, or None."""
    if str(path) == "" or path.name in ("", ".", ".."):
        return "it names no file"
    target = Path(os.path.realpath(path))
    try:
        os.stat(target)
    except (FileNotFoundError, NotADirectoryError):
        pass  # to be created: its folder is checked below
    except OSError as exc:  # a name too long, a loop of symlinks, ...
        return exc.strerror or str(exc)
    if target.is_dir():
        return "it is a folder"
    if target.exists() and not os.access(target, os.W_OK):
        return "permission denied"
    if target.exists() and not target.is_file():
        return None  # a pipe or device is written through: its folder does not matter
    folder = target.parent  # a file is replaced by a new one written beside it
    while not folder.exists():  # the writers create the missing folders
        folder = folder.parent
    if not folder.is_dir():
        return f"{str(folder)!r} is a file, not a folder"
    return None if os.access(folder, os.W_OK | os.X_OK) else \
        f"the folder {str(folder)!r} is not writable"


#: Bytes of memory a run holds per communication step: its reference, outputs and torques,
#: the result's log and errors and the CSV table (measured with tracemalloc: 776 for a
#: 50 s run of PD with --json and --csv, rounded up).
LOG_BYTES_PER_STEP = 1024


def available_memory() -> int | None:
    """Bytes of memory this machine has available (MemAvailable), None when unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, AttributeError):
        return None


def _size(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} PiB"


def check_log_memory(parser: argparse.ArgumentParser, what: str, t_end: float, dt: float,
                     at_once: int = 1) -> None:
    """The parser's error, before any run, when ``at_once`` runs of ``t_end / dt`` steps
    would need more memory for their logs than the machine has available.

    ``what`` names the values the steps come from, e.g. "--t-end 1e+07 with --dt 0.001".
    """
    steps = t_end / dt
    need = (steps + 1) * LOG_BYTES_PER_STEP * at_once
    have = available_memory()
    if math.isfinite(need) and (have is None or need <= have):
        return
    runs = "" if at_once == 1 else f" each, {at_once} runs at once"
    parser.error(f"{what} is {steps:.3g} steps{runs}: the logs would need about "
                 f"{_size(need)} of memory and this machine has "
                 f"{'an unknown amount' if have is None else _size(have)} available; "
                 "shorten the run or lengthen dt")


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


#: Bytes of memory a local Dask worker takes: its process and its nanny's (80 MiB each,
#: measured as the RSS of a worker after a run of PD).
WORKER_BYTES = 160 * 2**20


def workers(flag: str):
    """An argparse type: a count of local worker processes the machine's memory holds."""
    one = count(flag)

    def parse(text: str) -> int:
        n, have = one(text), available_memory()
        if have is not None and n * WORKER_BYTES > have:
            raise argparse.ArgumentTypeError(
                f"{flag} {text!r}: {n} worker processes would need about "
                f"{_size(n * WORKER_BYTES)} of memory ({_size(WORKER_BYTES)} each) and this "
                f"machine has {_size(have)} available")
        return n
    return parse


#: The finest FP search tolerance: near the ceiling (169.56) doubles are 2.8e-14 apart,
#: and a bisection asked for less than their spacing would never end.
FP_TOL_MIN = 1e-9


def fp_tolerance(flag: str):
    """An argparse type: a finite tolerance in FP of at least :data:`FP_TOL_MIN`."""
    return _checked(flag, float, "a number", lambda v: math.isfinite(v) and v >= FP_TOL_MIN,
                    f"a finite number >= {FP_TOL_MIN:g} (a finer bisection would never end)")


def positive(flag: str):
    """An argparse type: a finite number > 0."""
    return _checked(flag, float, "a number", lambda v: math.isfinite(v) and v > 0.0,
                    "a finite number > 0")


def non_negative(flag: str):
    """An argparse type: a finite number >= 0 (a time from the start of a run)."""
    return _checked(flag, float, "a number", lambda v: math.isfinite(v) and v >= 0.0,
                    "a finite number >= 0")


def positive_list(flag: str):
    """An argparse type: one or more finite numbers > 0, separated by commas, as a tuple."""
    one = positive(flag)

    def parse(text: str) -> tuple[float, ...]:
        return tuple(one(part.strip()) for part in text.split(","))
    return parse


def add_engine_flags(p: argparse.ArgumentParser, one: str = "") -> None:
    """``--workers``, ``--scheduler`` and ``--stepper``: where and how the runs of a command
    execute.

    ``one`` tells what ``--workers 1`` does when it differs from a cluster of one.
    """
    add_cluster_flags(p, one)
    add_stepper_flag(p)


def add_cluster_flags(p: argparse.ArgumentParser, one: str = "") -> None:
    """``--workers`` and ``--scheduler``: where the tasks of a command execute."""
    p.add_argument("--workers", type=workers("--workers"), default=2, metavar="N",
                   help=f"worker processes of the local Dask cluster (default 2{one})")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing Dask scheduler, e.g. tcp://host:8786, instead of a "
                        "local cluster")


def add_stepper_flag(p: argparse.ArgumentParser) -> None:
    """``--stepper``: which step engine makes a run's steps (docs/cli.md); ``--loop``, its
    old name, is still read (same values), hidden from the help."""
    p.add_argument("--stepper", choices=STEPPERS, default="auto",
                   help="compiled: numba's loop (controllers with a compiled law and "
                        "controller FMUs; the others are refused); python: the Python loop; "
                        "auto (default): compiled where it can and the run is long enough "
                        "to repay loading numba")
    # deprecated alias; SUPPRESS keeps --stepper's default and the flag out of --help
    p.add_argument("--loop", dest="stepper", choices=STEPPERS, default=argparse.SUPPRESS,
                   help=argparse.SUPPRESS)


def refuse_uncompiled(parser: argparse.ArgumentParser, stepper: str, controllers) -> None:
    """Exit 2 before any run when ``--stepper compiled`` meets a law without a compiled form."""
    if stepper != "compiled":
        return
    for key, controller in controllers:  # a controller FMU has a compiled loop of its own
        if controller.compiled_law() is None and controller.fmu_law() is None:
            parser.error(f"--stepper compiled: controller {key!r} ({type(controller).__name__}) "
                         "has no compiled law; use --stepper auto or python, or give it one "
                         "(docs/api.md, 'Your own controller, compiled')")


def read_robustness(parser: argparse.ArgumentParser, path: Path | None) -> dict | None:
    """The robustness.json of ``--robustness FILE``, or exit 2 naming what is wrong: it
    must map controller keys to objects whose ``fp_tolerated`` is a number or null (all
    the analysis reads of it, at its end)."""
    if path is None:
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        parser.error(f"--robustness {str(path)!r} is not a readable JSON file: {exc}")
    entries = data.items() if isinstance(data, dict) else [(None, data)]
    for key, entry in entries:
        value = entry.get("fp_tolerated") if isinstance(entry, dict) else entry
        if key is None or not (value is None or isinstance(value, (int, float))):
            parser.error(f"--robustness {str(path)!r} is not a robustness.json: "
                         + ("not an object of controller keys" if key is None else
                            f"{key!r} has no number fp_tolerated"))
    return data


def read_tuned(parser, folder: Path | None) -> dict | None:
    """The tune.json of ``--tuned DIR`` with its folder, or exit 2 naming what is wrong."""
    if folder is None:
        return None
    path = folder / "tune.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        parser.error(f"--tuned {str(folder)!r}: {str(path)!r} is not a readable tune.json: "
                     f"{exc}")
    missing = [k for k in _TUNE_KEYS if not isinstance(data, dict) or k not in data]
    if missing or not isinstance(data["controllers"], dict):  # read only by the report, last
        parser.error(f"--tuned {str(folder)!r}: {str(path)!r} is not a tune.json: "
                     + (f"no {missing[0]!r}" if missing else "'controllers' is no object"))
    return {**data, "folder": str(folder.absolute())}


#: What the report's fair comparison reads of a tune.json (docs/result-files.md).
_TUNE_KEYS = ("name", "budget", "seed", "objective", "controllers")


class CliParser(argparse.ArgumentParser):
    """argparse's parser, its sub-commands' too, whose refusal is two lines whatever the
    terminal's width: its own usage on one line, then the error naming the value."""

    def error(self, message: str):
        usage = " ".join(self.format_usage().split())
        self.exit(2, f"{usage}\n{self.prog}: error: {message}\n")


def own_usage(parser: argparse.ArgumentParser) -> None:
    """Give each parser its own as ``args.usage_parser``: the innermost sub-command's
    wins, so that a handler's refusal prints that sub-command's usage, not the top's."""
    parser.set_defaults(usage_parser=parser)
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in action.choices.values():
                own_usage(child)
