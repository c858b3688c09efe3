"""Progress of a batch on stderr: rich bars with an ETA on a terminal, plain timed lines with the ETA in logs."""

from __future__ import annotations

import atexit
import sys
import threading
import time
from collections.abc import Mapping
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


class _Bars:
    """The one rich display of a terminal: parts that run at once (reproduce's sweep
    beside its analysis) are bars of it, one above the other; two live displays on one
    stream would overwrite each other. It stops when its last bar ends, or at exit
    (rich hides the cursor while it draws)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.display = None
        self.open = 0
        self.registered = False

    def add(self, source: RunProgress):
        """A bar for ``source``, its figures read from it at each redraw (elapsed and ETA
        move between updates too)."""
        with self.lock:
            if self.display is None:
                from rich.console import Console
                from rich.progress import BarColumn, Progress, ProgressColumn, TextColumn
                from rich.text import Text

                class Figures(ProgressColumn):
                    def render(self, task) -> Text:
                        return Text(task.fields["source"].figures(brief=True))

                # a stream rich proxies while another display draws: the file behind it
                stream = getattr(source.stream, "rich_proxied_file", source.stream)
                self.display = Progress(
                    TextColumn("{task.description}"), BarColumn(bar_width=16), Figures(),
                    console=Console(file=stream, force_terminal=True, highlight=False),
                    # other lines on stderr are printed above the bars; stdout's only when
                    # it is a terminal too, never into stderr when it is a pipe or a file
                    redirect_stdout=_isatty(sys.stdout))
                self.display.start()
                if not self.registered:
                    atexit.register(self.stop)
                    self.registered = True
            self.open += 1
            return self.display, self.display.add_task(source.label, total=source.total or None,
                                                       source=source)

    def remove(self) -> None:
        with self.lock:
            self.open -= 1
            if self.open == 0:
                self._stop()

    def stop(self) -> None:
        with self.lock:
            self._stop()

    def _stop(self) -> None:
        if self.display is not None:
            self.display.stop()
            self.display = None


_BARS = _Bars()


def _isatty(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


class RunProgress:
    """Items done (runs, searches, trials, tasks), their outcomes so far, rate and ETA.

    On a terminal a rich bar is drawn and redrawn (at most every ``refresh`` s), beside
    the same figures as the plain line; when the stream is not a terminal (CI logs,
    files, a pipe) a plain line is written every ``interval`` seconds, so logs get a
    readable line each few seconds. The last update always writes a final line. Every
    command's progress goes through this class.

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
        Seconds between redraws on a terminal.
    unit : str
        What is counted, plural (``"runs"``, ``"steps"``).
    failures : bool
        Show the outcomes (callers of the callback form do not count them).
    """

    def __init__(self, label: str, total: int = 0, *, quiet: bool = False,
                 stream: TextIO | None = None, interval: float = 5.0,
                 tty: bool | None = None, refresh: float = 0.2, unit: str = "runs",
                 failures: bool = True) -> None:
        self.label, self.total, self.quiet = label, int(total), quiet
        self.unit, self.failures = unit, failures
        self.stream = sys.stderr if stream is None else stream
        self.tty = _isatty(self.stream) if tty is None else tty
        self.interval = interval if not self.tty else refresh
        self.done = 0
        #: items by outcome other than "ok", in the words of the result files
        self.outcomes: dict[str, int] = {}
        self._start = time.perf_counter()
        self._last = -float("inf")
        self._bar = None
        self._closed = False

    @property
    def failed(self) -> int:
        """Items whose outcome is not ok."""
        return sum(self.outcomes.values())

    def figures(self, brief: bool = False) -> str:
        """What the line says after its label: done of total, outcomes, rate, ETA (beside
        a bar, ``brief``: without the percentage and the rate, so that it fits a line)."""
        elapsed = time.perf_counter() - self._start
        rate = self.done / elapsed if elapsed > 0 else 0.0
        pct = 100.0 * self.done / self.total if self.total else 100.0
        eta = format_duration((self.total - self.done) / rate) if rate > 0 else "-"
        counts = ""
        if self.failures:  # "ok" and each other status as the result files name it
            counts = "".join(f", {n} {word}" for word, n in
                             [("ok", self.done - self.failed), *sorted(self.outcomes.items())])
        if brief:
            return (f"{self.done}/{self.total} {self.unit}{counts}, "
                    f"elapsed {format_duration(elapsed)}, ETA {eta}")
        return (f"{self.done}/{self.total} {self.unit} ({pct:.0f} %){counts}, "
                f"{rate:.3g} {self.unit}/s, elapsed {format_duration(elapsed)}, ETA {eta}")

    def line(self) -> str:
        """The current progress line (without line ending)."""
        return f"{self.label}: {self.figures()}"

    def _write(self, final: bool) -> None:
        if self.tty:
            self._draw(final)
            return
        self.stream.write(self.line() + "\n")
        self.stream.flush()

    def _draw(self, final: bool) -> None:
        """The bar on the terminal's one display; removed from it (left drawn) at the end."""
        if self._bar is None:
            self._bar = _BARS.add(self)
        display, task = self._bar
        display.update(task, completed=self.done, total=self.total or None)
        if final:
            display.refresh()
            _BARS.remove()

    def update(self, done: int = 0, outcomes: Mapping[str, int] | None = None) -> None:
        """Count ``done`` more items, ``outcomes`` of them by status other than ``"ok"``
        (``{"off-track": 2}``), and maybe write a line."""
        self.done += done
        for word, n in (outcomes or {}).items():
            if n:
                self.outcomes[word] = self.outcomes.get(word, 0) + n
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
