"""Ctrl-C for a command and its helper processes: the children never see it, the parent stops every batch at once."""

from __future__ import annotations

import contextlib
import signal
import threading
import weakref
from collections.abc import Callable, Iterator

__all__ = ["Interrupted", "children_ignore_sigint", "interrupt_requested", "on_interrupt",
           "install_sigint_handler", "check_interrupt"]

#: Set once Ctrl-C reached this process; batches running on other threads stop on it.
interrupt_requested = threading.Event()
# What stops at Ctrl-C (each open engine's batches); weak, so a closed engine is dropped.
_stoppers: weakref.WeakSet = weakref.WeakSet()


class Interrupted(KeyboardInterrupt):
    """A batch stopped because Ctrl-C reached this process (raised on any thread)."""


@contextlib.contextmanager
def children_ignore_sigint() -> Iterator[None]:
    """Ignore SIGINT in this process while it starts processes, which keep ignoring it.

    Ctrl-C in a terminal signals the whole foreground process group: Dask's workers and
    the drawing process would each print a traceback of their own. An ignored signal
    stays ignored across fork and exec, and Python then leaves it so (asyncio's runner
    too), so the processes started here never see it: their parent ends them. A blocked
    signal would not do: Python's process spawning gives the child an empty mask. The
    cost is that a Ctrl-C in this short window (a cluster's start) is not seen here.
    Off the main thread, or without SIGINT, this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def on_interrupt(stopper) -> None:
    """Call ``stopper.stop()`` (from a thread of its own) when Ctrl-C arrives."""
    _stoppers.add(stopper)


def _stop_all() -> None:
    for stopper in list(_stoppers):
        with contextlib.suppress(Exception):  # a closing engine: nothing left to stop
            stopper.stop()


def install_sigint_handler() -> Callable:
    """Make Ctrl-C stop every batch of this process, then raise KeyboardInterrupt here.

    Returns the previous handler (None, and nothing installed, off the main thread,
    where Python cannot set one). The batches are stopped from a new thread: the handler
    runs between two bytecodes of the main thread, which may hold the very locks
    stopping needs.
    """
    def handler(signum, frame):
        if interrupt_requested.is_set():
            return  # a second Ctrl-C must not break the shutdown the first one started
        interrupt_requested.set()
        threading.Thread(target=_stop_all, name="stop-batches", daemon=True).start()
        raise KeyboardInterrupt

    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGINT, handler)


def check_interrupt() -> None:
    """Raise :class:`Interrupted` if Ctrl-C reached this process (a batch's loop calls it)."""
    if interrupt_requested.is_set():
        raise Interrupted

