"""The ``--log-variables`` flag: a controller FMU's outputs and locals logged as columns of the runs' CSV logs."""

from __future__ import annotations

import argparse
from collections.abc import Iterable

__all__ = ["add_log_variables_flag", "check_log_variables"]


def _names(text: str) -> tuple[str, ...]:
    """An argparse type: the comma-separated variable names of ``--log-variables``."""
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise argparse.ArgumentTypeError(f"--log-variables {text!r} names no variable")
    return names


def add_log_variables_flag(p: argparse.ArgumentParser) -> None:
    """Add ``--log-variables NAMES`` to the parser of a command that writes signal logs."""
    p.add_argument("--log-variables", type=_names, default=(), metavar="NAMES",
                   help="comma-separated real outputs or locals of the controller FMU(s) "
                        "to log as CSV columns controller.NAME (e.g. an integral state); "
                        "each must be a variable of every controller FMU run")


def check_log_variables(parser: argparse.ArgumentParser, names: tuple[str, ...],
                        controllers: Iterable[str]) -> None:
    """Exit 2 before any run when ``names`` cannot be logged: no controller FMU among
    ``controllers``, or a name that one of them cannot log (the message lists what it can)."""
    if not names:
        return
    from scara_cosim.control import is_fmu_path
    from scara_cosim.fmi import ControllerFmuError
    from scara_cosim.fmi.logged_variables import checked_log_variables

    controllers = list(controllers)
    fmus = [c for c in controllers if is_fmu_path(c)]
    if not fmus:
        parser.error(f"--log-variables {','.join(names)}: none of the controllers "
                     f"({', '.join(controllers)}) is a controller FMU, and only a controller "
                     "FMU has variables to log")
    for fmu in fmus:
        try:
            checked_log_variables(fmu, names)
        except ControllerFmuError as exc:
            parser.error(f"--log-variables: {exc}")
