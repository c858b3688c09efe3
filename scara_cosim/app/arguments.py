"""Checks every sub-command makes of its output paths before any run starts."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["writable_dir", "writable_file"]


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
    """The parser's error unless ``path`` (when given) can be created or appended to."""
    if path is None:
        return
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "a"):
            pass
    except OSError as exc:
        parser.error(f"{flag} {str(path)!r} cannot be written: {exc.strerror or exc}")
