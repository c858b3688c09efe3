"""Which variables of a controller FMU a run may log beside its torques: its real outputs and locals, checked by name."""

from __future__ import annotations

import functools
from collections.abc import Iterable
from pathlib import Path

import fmpy

from .controller_fmu import ControllerFmuError

__all__ = ["LOGGABLE_CAUSALITIES", "loggable_variables", "checked_log_variables"]

#: Causalities of the variables a run may log: what the FMU computes (its inputs are the
#: log's own signals, its parameters its gains).
LOGGABLE_CAUSALITIES = ("output", "local")
_REAL_TYPES = ("Real", "Float64")
# a CSV column name holds neither (the header is split at commas; fmpy strips quotes)
_CSV_BREAKERS = (",", '"', "\n", "\r")


@functools.lru_cache(maxsize=32)
def _variables(path: str, mtime: float) -> tuple[tuple[str, str, str, bool], ...]:
    """(name, causality, type, scalar) of every variable, in model-description order."""
    del mtime  # part of the cache key only: an FMU rebuilt in place is read again
    md = fmpy.read_model_description(path, validate=False)
    return tuple((v.name, v.causality, v.type, not getattr(v, "dimensions", None))
                 for v in md.modelVariables)


def _read(path: str | Path) -> tuple[tuple[str, str, str, bool], ...]:
    file = Path(path)
    try:
        mtime = file.stat().st_mtime
        return _variables(str(file.resolve()), mtime)
    except Exception as exc:  # a missing file, or fmpy's reader on a bad archive
        raise ControllerFmuError(f"controller FMU {path}: its variables cannot be read: "
                                 f"{exc}") from None


def loggable_variables(path: str | Path) -> tuple[str, ...]:
    """The names of the variables of the controller FMU ``path`` that a run can log: its
    real scalar outputs and locals (:data:`LOGGABLE_CAUSALITIES`), the torques included,
    in model-description order.

    Raises
    ------
    ControllerFmuError
        If its model description cannot be read.
    """
    return tuple(name for name, causality, kind, scalar in _read(path)
                 if causality in LOGGABLE_CAUSALITIES and kind in _REAL_TYPES and scalar)


def checked_log_variables(path: str | Path, names: Iterable[str],
                          shown_as: str | None = None) -> tuple[str, ...]:
    """``names`` as a tuple, once each checked to be a variable the run can log.

    Parameters
    ----------
    path : str or Path
        The controller FMU in this process.
    names : iterable of str
        The variables to log, in the order of the log's columns.
    shown_as : str, optional
        How the message names the FMU (the path as the study was given); ``path`` by
        default.

    Raises
    ------
    ControllerFmuError
        A :class:`ValueError` naming the variable that is not one of the FMU's, or not a
        real scalar output or local, or is given twice; the message lists the variables
        it can log.
    """
    names, shown = tuple(names), path if shown_as is None else shown_as
    if not names:  # nothing to check: the model description is not read again
        return names
    found = {name: (causality, kind, scalar) for name, causality, kind, scalar in _read(path)}
    can = list(loggable_variables(path))
    has = f"the variables it can log (real outputs and locals) are {can}"
    for name in names:
        if name not in found:
            raise ControllerFmuError(f"controller FMU {shown}: no variable {name!r} to log; "
                                     f"{has}")
        causality, kind, scalar = found[name]
        if kind not in _REAL_TYPES or not scalar:
            what = f"of type {kind}" if kind not in _REAL_TYPES else "an array"
            raise ControllerFmuError(f"controller FMU {shown}: variable {name!r} is {what}, "
                                     f"not a real scalar; {has}")
        if causality not in LOGGABLE_CAUSALITIES:
            article = "an" if causality[:1] in "aeiou" else "a"
            raise ControllerFmuError(f"controller FMU {shown}: variable {name!r} is "
                                     f"{article} {causality}, not an output or a local; {has}")
        if any(c in name for c in _CSV_BREAKERS):
            raise ControllerFmuError(f"controller FMU {shown}: variable {name!r} cannot be "
                                     "a CSV column (it holds a comma, quote or line break)")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ControllerFmuError(f"controller FMU {shown}: variable(s) {twice} named twice "
                                 "to log")
    return names
