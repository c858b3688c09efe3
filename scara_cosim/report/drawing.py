"""Figures drawn in a process of their own, so that a study's next phase runs while they are written."""

from __future__ import annotations

import concurrent.futures
import functools
import multiprocessing
from collections.abc import Callable
from concurrent.futures.process import BrokenProcessPool

__all__ = ["Drawer"]


class Drawer:
    """Draws figures one after another, in a process of its own or in place.

    Drawing the study's figures is some 20 s of Python work in a quick reproduction.
    In this process it would hold the interpreter lock that the study's orchestration
    needs (the fits of the forensics, the results coming back from the cluster) while
    the cluster's workers wait for their next tasks. In the background a spawned
    process draws them, on whichever core is free, and the study goes on at once. In
    place (``background=False``), each figure is drawn when submitted, as a plain call
    would.

    Use it as a context manager: leaving waits for every figure already submitted (an
    interruption keeps them), and raises the first drawing error unless another error
    is already on its way.
    """

    def __init__(self, background: bool = True) -> None:
        self._pool = None
        if background:
            # spawn, as Dask's workers: a forked copy of a process with the cluster's
            # threads running is not safe. (A command's Ctrl-C is its own to answer: its
            # children start ignoring it, scara_cosim/engine/interrupts.py.)
            self._pool = concurrent.futures.ProcessPoolExecutor(
                1, mp_context=multiprocessing.get_context("spawn"))
            # the process starts and loads matplotlib while the study starts its cluster
            self._pool.submit(_load_matplotlib)
        self._pending: list[tuple[str, concurrent.futures.Future, Callable]] = []

    def submit(self, plot: Callable, /, *args, **kwargs) -> None:
        """Draw ``plot(*args, **kwargs)``, now (in place) or in turn in the drawing process.

        In the background ``plot`` and the arguments are pickled: a function of a module
        and the study's result objects.
        """
        if self._pool is None:
            plot(*args, **kwargs)
            return
        job = functools.partial(_draw, plot, args, kwargs)
        try:
            future = self._pool.submit(job)
        except BrokenProcessPool:  # the drawing process was killed: draw here from now on
            self._pool.shutdown(wait=True)
            self._pool = None
            job()
            return
        self._pending.append((getattr(plot, "__qualname__", repr(plot)), future, job))

    def wait(self) -> None:
        """Return when every figure submitted so far is drawn.

        This process, idle otherwise, draws the figures the drawing process has not
        started yet, the last first, so the two meet in the middle of the queue. If the
        drawing process died, the figures it had not finished are drawn here.

        Raises
        ------
        Exception
            The first drawing that failed, with a note naming the function.
        """
        pending, self._pending = self._pending, []
        for name, future, job in reversed(pending):
            if future.cancel():
                self._raise_as_drawing(name, job)
        for name, future, job in pending:
            if future.cancelled():
                continue
            if isinstance(future.exception(), BrokenProcessPool):
                # the drawing process was killed: what it had not drawn is drawn here
                self._raise_as_drawing(name, job)
            else:
                self._raise_as_drawing(name, future.result)

    @staticmethod
    def _raise_as_drawing(name: str, call: Callable) -> None:
        try:
            call()
        except Exception as error:
            error.add_note(f"(while drawing the figure of {name})")
            raise

    def __enter__(self) -> Drawer:
        return self

    def __exit__(self, kind, error, trace) -> None:
        interrupted = kind is not None and issubclass(kind, KeyboardInterrupt)
        try:
            if error is None:
                self.wait()
        finally:
            if self._pool is not None:
                # Ctrl-C: the figure being drawn is finished, the queued ones dropped (a
                # resumed study draws them again)
                self._pool.shutdown(wait=True, cancel_futures=interrupted)


def _draw(plot: Callable, args: tuple, kwargs: dict) -> None:
    # what a plot returns (a path, a closed figure) stays in the drawing process
    plot(*args, **kwargs)


def _load_matplotlib() -> None:
    import matplotlib

    # the project's figures need no backend (figure_file.new_figure); this process has
    # no screen, so a plot function that does use pyplot draws off-screen here, and
    # Agg is selected in this process only
    matplotlib.use("Agg")
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401
