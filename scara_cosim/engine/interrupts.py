"""Ctrl-C for a command and its helper processes: the children never see it, the parent stops every batch at once."""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
import weakref
from collections.abc import Callable, Iterator

__all__ = ["Interrupted", "children_ignore_sigint", "interrupt_requested", "on_interrupt",
           "install_sigint_handler", "check_interrupt", "interrupts_deferred"]

#: Set once Ctrl-C reached this process; batches running on other threads stop on it.
interrupt_requested = threading.Event()
# What stops at Ctrl-C (each open engine's batches); weak, so a closed engine is dropped.
_stoppers: weakref.WeakSet = weakref.WeakSet()


class Interrupted(KeyboardInterrupt):
    """A batch stopped because Ctrl-C reached this process (raised on any thread)."""


# libc's sigaction, for the few milliseconds of a spawn: Python's signal.signal works on
# the main thread only, and processes are spawned on Dask's and multiprocessing's threads.
_SIGACTION_SIZE = 256  # more than struct sigaction anywhere; its handler comes first
_spawn_lock = threading.Lock()
_spawning = 0
_saved = None


def _sigaction():
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    libc.sigaction.argtypes = (ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p)
    return libc.sigaction, ctypes


def _ignore_sigint_for_spawn(enter: bool) -> None:
    """Make SIGINT ignored process-wide (first spawn in), or restore Python's handler
    exactly, flags included (last spawn out)."""
    global _spawning, _saved
    sigaction, ctypes = _sigaction()
    with _spawn_lock:
        _spawning += 1 if enter else -1
        if enter and _spawning == 1:
            _saved = ctypes.create_string_buffer(_SIGACTION_SIZE)
            sigaction(signal.SIGINT, None, _saved)
            ignore = ctypes.create_string_buffer(_saved.raw, _SIGACTION_SIZE)
            ctypes.c_void_p.from_buffer(ignore).value = int(signal.SIG_IGN)
            sigaction(signal.SIGINT, ignore, None)
        elif not enter and _spawning == 0:
            sigaction(signal.SIGINT, _saved, None)


def children_ignore_sigint() -> None:
    """From now on every process this one spawns starts with SIGINT ignored.

    Ctrl-C in a terminal signals the whole foreground process group: Dask's workers and
    nannies and the drawing process would each print a traceback of their own. An
    ignored signal stays ignored across fork and exec, and Python (asyncio's runner too)
    then leaves it so: the children never see Ctrl-C, and this process, which ends them,
    answers it alone. multiprocessing starts every process through
    ``multiprocessing.util.spawnv_passfds``; around that call alone SIGINT is ignored
    here too (a blocked mask would not do: the spawn gives the child an empty one), so a
    Ctrl-C is missed only if it lands within the fork and exec themselves. Windows has
    no process groups to signal: nothing to do there.
    """
    from multiprocessing import util

    if not hasattr(signal, "SIGINT") or sys.platform == "win32":
        return
    spawn = util.spawnv_passfds
    if getattr(spawn, "ignores_sigint", False):
        return

    def spawnv_passfds(*args, **kwargs):
        _ignore_sigint_for_spawn(True)
        try:
            return spawn(*args, **kwargs)
        finally:
            _ignore_sigint_for_spawn(False)

    spawnv_passfds.ignores_sigint = True
    util.spawnv_passfds = spawnv_passfds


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
        global _pending
        if interrupt_requested.is_set():
            return  # a second Ctrl-C must not break the shutdown the first one started
        interrupt_requested.set()
        threading.Thread(target=_stop_all, name="stop-batches", daemon=True).start()
        if _deferring:
            _pending = True  # raised when the section that must not be cut ends
            return
        raise KeyboardInterrupt

    global _pending
    if threading.current_thread() is not threading.main_thread():
        return None
    _pending = False
    children_ignore_sigint()
    return signal.signal(signal.SIGINT, handler)


_deferring = 0  # depth of interrupts_deferred() sections (main thread only)
_pending = False


@contextlib.contextmanager
def interrupts_deferred() -> Iterator[None]:
    """A section Ctrl-C must not cut (a cluster half started cannot be closed cleanly):
    a Ctrl-C meanwhile stops the batches at once and raises KeyboardInterrupt at its end.
    """
    global _deferring, _pending
    _deferring += 1
    try:
        yield
    finally:
        _deferring -= 1
    if _deferring == 0 and _pending:
        _pending = False
        raise KeyboardInterrupt


def check_interrupt() -> None:
    """Raise :class:`Interrupted` if Ctrl-C reached this process (a batch's loop calls it)."""
    if interrupt_requested.is_set():
        raise Interrupted

