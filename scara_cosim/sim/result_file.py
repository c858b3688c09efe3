"""The one writer of the project's result files (JSON, CSV): complete or absent, never half written."""

from __future__ import annotations

import json
import os
import stat
from collections.abc import Callable
from pathlib import Path
from typing import TextIO

__all__ = ["write_json", "write_atomic", "gains_record"]


def write_json(path: str | Path, data) -> Path:
    """Write ``data`` as indented JSON to ``path`` (as :func:`write_atomic`) and return
    the path. numpy scalars become floats."""
    text = json.dumps(data, indent=2, default=float) + "\n"  # a bad value fails before any write
    return write_atomic(path, lambda f: f.write(text))


def _plain(value):
    """A gain as JSON: a pair as a list, a number as a float, anything else as its text."""
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    return str(value)


def gains_record(controller) -> dict[str, object]:
    """The gains a controller runs with, as result files record them (the key ``gains``):
    by constructor argument, a pair as ``[joint 1, joint 2]`` (a controller FMU: its real
    parameters; a law of your own may report none). No run reads it back."""
    return {name: _plain(value) for name, value in controller.gains().items()}


def write_atomic(path: str | Path, write: Callable[[TextIO], object]) -> Path:
    """Write a text file with ``write(file)`` and return ``path``.

    A regular file (or one that does not exist yet) gets the text in a hidden neighbour
    first, which is then renamed over it: a killed process leaves the previous file or
    the new one, so no result already written is lost to a half-written replacement. A
    symlink is followed: its target is replaced, the link kept. Anything else that exists
    (a pipe, a device such as /dev/stdout) is written through, never replaced. Missing
    folders are created.

    Raises
    ------
    OSError
        If the folder or the file cannot be written (no space left, a folder at
        ``path``, ...); no temporary file is left behind and ``path`` is unchanged.
    """
    path = Path(path)
    target = Path(os.path.realpath(path))
    try:
        mode = os.stat(target).st_mode
    except FileNotFoundError:
        mode = None
    if mode is not None and stat.S_ISDIR(mode):
        raise IsADirectoryError(21, "Is a directory", str(path))
    if mode is not None and not stat.S_ISREG(mode):
        with open(target, "w", encoding="utf-8") as f:
            write(f)
        return path
    target.parent.mkdir(parents=True, exist_ok=True)
    # A name of its own per writer (two processes never share a temporary file); created
    # through os.open so that the umask gives the result the mode a plain open would.
    tmp = target.with_name(f".{target.name}.{os.getpid()}.{os.urandom(4).hex()}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        with open(fd, "w", encoding="utf-8") as f:
            write(f)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path
