"""Progress of a batch on stderr: a rewritten line on a terminal, plain timed lines in logs."""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["RunProgress", "format_duration"]


def format_duration(seconds: float) -> str:
    """``"42 s"``, ``"3 min 05 s"`` or ``"2 h 07 min"``."""
    s = int(round(max(seconds, 0.0)))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {(s % 3600) // 60:02d} min"


class RunProgress:
    """Items done (runs, searches, steps), failures so far, rate and ETA.

    On a terminal the line is rewritten in place (at most every ``refresh`` s); when the
    stream is not a terminal (CI logs, files) a plain line is written every ``interval``
    seconds, so logs get a readable line each few seconds instead of one long line of
    carriage returns. The last update always writes a final line. Every command's
    progress goes through this class.

    Parameters
    ----------
    label : str
        What runs (``"sweep friction and payload"``).
    total : int
        Items expected (runs a resume skips are not counted); the ``(done, total)``
        callback form sets it.
    quiet : bool
        Write nothing.
    stream : text stream, optional
        Default ``sys.stderr``.
    interval : float
        Seconds between plain lines.
    tty : bool, optional
        Force terminal or plain mode; default ``stream.isatty()``.
    refresh : float
        Seconds between rewrites on a terminal.
    unit : str
        What is counted, plural (``"runs"``, ``"steps"``).
    failures : bool
        Show the failure count (callers of the callback form do not count failures).
    """

    def __init__(self, label: str, total: int = 0, *, quiet: bool = False,
                 stream: TextIO | None = None, interval: float = 5.0,
                 tty: bool | None = None, refresh: float = 0.2, unit: str = "runs",
                 failures: bool = True) -> None:
        self.label, self.total, self.quiet = label, int(total), quiet
        self.unit, self.failures = unit, failures
        self.stream = sys.stderr if stream is None else stream
        self.tty = self._isatty() if tty is None else tty
        self.interval = interval if not self.tty else refresh
        self.done = self.failed = 0
        self._start = time.perf_counter()
        self._last = -float("inf")
        self._width = 0
        self._closed = False

    def _isatty(self) -> bool:
        try:
            return self.stream.isatty()
        except (AttributeError, ValueError):
            return False

    def line(self) -> str:
        """The current progress line (without line ending)."""
        elapsed = time.perf_counter() - self._start
        rate = self.done / elapsed if elapsed > 0 else 0.0
        pct = 100.0 * self.done / self.total if self.total else 100.0
        eta = format_duration((self.total - self.done) / rate) if rate > 0 else "-"
        failed = f", {self.failed} failed" if self.failures else ""
        return (f"{self.label}: {self.done}/{self.total} {self.unit} ({pct:.0f} %){failed}, "
                f"{rate:.3g} {self.unit}/s, elapsed {format_duration(elapsed)}, ETA {eta}")

    def _write(self, final: bool) -> None:
        text = self.line()
        if self.tty:
            # pad over the end of a longer previous line
            self.stream.write("\r" + text.ljust(self._width) + ("\n" if final else ""))
            self._width = len(text)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def update(self, done: int = 0, failed: int = 0) -> None:
        """Count ``done`` more items, ``failed`` of them failures, and maybe write a line."""
        self.done += done
        self.failed += failed
        if self.quiet or self._closed:
            return
        now = time.perf_counter()
        final = self.done >= self.total
        if not final and now - self._last < self.interval:
            return
        self._last = now
        self._write(final)
        self._closed = final

    def __call__(self, done: int, total: int) -> None:
        """``(done, total)`` callback form, as the experiments' progress hooks call it."""
        self.total = total
        self.update(done - self.done)

    def close(self) -> None:
        """Write the final line if the last update did not (an interrupted batch)."""
        if not (self.quiet or self._closed):
            self._write(True)
            self._closed = True
