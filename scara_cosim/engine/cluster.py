"""Dask execution: an embedded LocalCluster or an existing scheduler, chunked tasks, streamed results."""

from __future__ import annotations

import contextlib
import hashlib
import logging
import math
import os
import socket
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from .errors import EngineError
from .interrupts import check_interrupt, interrupts_deferred, on_interrupt
from .worker import FmuHere, FmuOnWorkers, WorkerContext, plugin_name

if TYPE_CHECKING:
    from distributed import Client

# dask and distributed (about 0.5 s to import) load only when a cluster is started or
# reached: a single run, or a batch run in this process, never needs them.

__all__ = ["Engine", "engine_for", "chunk_size", "STEP_COST", "split", "LOCAL_WORKER_CONFIG"]

#: Seconds per co-simulation step of one run (measured: 1 s for 130,000 steps), used
#: only to size chunks.
STEP_COST = 8e-6
#: A chunk should take about this long: far above the scheduler's cost per task
#: (milliseconds), short enough that a lost worker costs little work.
TARGET_CHUNK_SECONDS = 2.0
#: Chunks per worker thread at least, so the load evens out at the end of a sweep.
CHUNKS_PER_THREAD = 4
_CONNECT_TIMEOUT = "20s"
#: What distributed (2024-2025) asserts when a LocalCluster closes while a nanny is starting
#: again a worker process that died: the new process has no pid yet.
_NOT_STARTED = "can only join a started process"
#: Settings of the embedded cluster's workers. Dask's statistical profiler samples the
#: running task's stack every 10 ms; over a Python co-simulation loop that costs a few
#: per cent of every run, for a dashboard view we do not serve. Dask also starts its
#: workers with glibc's MALLOC_TRIM_THRESHOLD_ set, which turns off glibc's adaptive mmap
#: threshold: every run's signal log (tens of MB) is then mapped afresh and page-faulted
#: in, a fifth of a run's time in system calls (benchmarks/bench_worker_memory.py). None
#: unsets it, so a worker reuses its freed log memory as this process does.
#:
#: Two settings make a worker's death cost its own task only, and never the cluster
#: (held for the engine's life: the LocalCluster in this process reads the second one
#: at each death). With Dask's default worker-saturation of 1.1, a worker of one thread
#: is sent a second task before the first ends, and when a task kills its process the
#: task queued behind it counts a death too: 4 such deaths fail it as KilledWorker
#: though it never ran. At 1.0 a worker holds only the task it runs. And 15 s
#: (lost-worker-timeout) after a worker's death, a LocalCluster closes for good the
#: nanny of a worker that is not registered at that instant, which a worker that dies
#: again and again often is: the cluster then ends with no worker at all.
LOCAL_WORKER_CONFIG = {"distributed.worker.profile.enabled": False,
                       "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
                       "distributed.scheduler.worker-saturation": 1.0,
                       "distributed.deploy.lost-worker-timeout": "3650 days"}
#: Dask warns (a UserWarning, three lines on stderr, not a log record that silence_logs
#: keeps back) when a server's scratch folder takes over a second to make: on a busy
#: machine a worker restarted after a crash often does, and the warning then stands
#: among the command's own lines. The filter goes to the worker processes through their
#: environment at spawn (the warning is raised before any plugin of ours runs there).
SCRATCH_WARNING = "ignore:Creating scratch directories:UserWarning"


def _probe(address: str) -> None:
    """Fail fast on a ``tcp://`` scheduler address that refuses connections.

    Dask's client retries a refused connection until its timeout; a plain socket says at
    once that nothing listens there. Other protocols are left to Dask.

    Raises
    ------
    EngineError
        If the address is malformed or nothing accepts a connection on it.
    """
    scheme, sep, rest = address.partition("://")
    if sep and scheme != "tcp":
        return
    host, _, port = (rest if sep else address).rpartition(":")
    try:
        number = int(port)
    except ValueError:
        raise EngineError(f"scheduler address {address!r} must look like tcp://HOST:PORT") \
            from None
    try:
        socket.create_connection((host.strip("[]") or "127.0.0.1", number), timeout=10).close()
    except OSError as exc:
        raise EngineError(f"cannot reach the Dask scheduler at {address}: "
                          f"{exc.strerror or exc}") from None


def chunk_size(n_runs: int, run_seconds: float, threads: int) -> int:
    """Runs per task: at most about :data:`TARGET_CHUNK_SECONDS` of work, at least
    :data:`CHUNKS_PER_THREAD` tasks per worker thread when there are enough runs, and,
    where one exists, a size that makes the number of tasks a multiple of the threads.

    The last rule is what lets 2 workers run twice as fast: 11 equal tasks on 2 workers
    take 6 task times, 12 of 11/12 the size take 6 of those shorter times.
    """
    threads = max(threads, 1)
    by_time = max(1, int(TARGET_CHUNK_SECONDS / max(run_seconds, 1e-9)))
    size = max(1, min(by_time, math.ceil(n_runs / (CHUNKS_PER_THREAD * threads))))
    for smaller in range(size, max(size // 2, 1) - 1, -1):
        if math.ceil(n_runs / smaller) % threads == 0:
            return smaller
    return size


def split(items: Sequence, size: int) -> list[tuple]:
    """``items`` in order, in the fewest chunks of at most ``size`` items, their lengths
    differing by one at most (so no short last chunk leaves a worker idle)."""
    if size < 1:
        raise ValueError(f"size={size!r} must be >= 1")
    count = math.ceil(len(items) / size)
    base, extra = divmod(len(items), count) if count else (0, 0)
    chunks, start = [], 0
    for i in range(count):
        end = start + base + (i < extra)
        chunks.append(tuple(items[start:end]))
        start = end
    return chunks


class Engine:
    """Where a batch of runs executes; use it as a context manager.

    Without ``scheduler`` it starts a :class:`distributed.LocalCluster` of ``workers``
    single-threaded worker processes on 127.0.0.1 (its HTTP endpoints bound there on a
    free port); with ``scheduler`` (``tcp://host:8786``) it connects to a running cluster
    and leaves it running. Workers that die are restarted by their nanny and Dask runs
    their tasks again elsewhere. With ``in_process`` there is no Dask at all: the same
    calls run the tasks one after the other in this process (see :meth:`for_batch`).

    Parameters
    ----------
    workers : int
        Worker processes of the embedded cluster.
    scheduler : str, optional
        Address of an existing scheduler.
    in_process : bool
        Run every task here, in order (no cluster; ``workers`` and ``scheduler`` unused).
    preload : sequence of str
        Modules the embedded cluster's workers import before their first task, besides
        :data:`~scara_cosim.engine.processes.WORKER_MODULES` (once, in the server they
        are forked from, where the platform has one: :mod:`.processes`).

    See Also
    --------
    scara_cosim.study.run_tasks : runs on an engine, made for the batch when not given.

    Examples
    --------
    The same calls with a cluster run the tasks in worker processes:

    >>> from scara_cosim.engine import Engine
    >>> with Engine(in_process=True) as engine:
    ...     engine.map(abs, [-1, 2, -3])
    [1, 2, 3]
    """

    def __init__(self, workers: int = 2, scheduler: str | None = None, *,
                 in_process: bool = False, preload: Sequence[str] = ()) -> None:
        if workers < 1:
            raise ValueError(f"workers={workers!r} must be >= 1")
        if in_process and scheduler:
            raise ValueError(f"scheduler={scheduler!r} and in_process exclude each other")
        self.workers, self.scheduler, self.in_process = int(workers), scheduler, in_process
        self.preload = tuple(preload)
        self.client: Client | None = None
        self._fmus: dict[str, FmuOnWorkers | FmuHere] = {}
        self._stack = contextlib.ExitStack()
        self._cluster = None  # the LocalCluster this engine started, if any
        self._live: dict = {}  # key to the future of every task out (what stop() cancels)

    @classmethod
    def for_batch(cls, workers: int = 2, scheduler: str | None = None,
                  tasks: int | None = None, preload: Sequence[str] = ()) -> Engine:
        """The engine the study commands use: Dask unless there is nothing to share.

        A scheduler address always means that cluster. Otherwise one worker, or a batch
        of a single task, runs in this process (no cluster to start); more start a
        LocalCluster of ``workers`` processes.
        """
        alone = workers <= 1 or (tasks is not None and tasks <= 1)
        return cls(workers, scheduler, in_process=alone and not scheduler, preload=preload)

    def describe(self) -> str:
        """Where the work runs, for logs and manifests."""
        if self.in_process:
            return "this process"
        return self.scheduler or f"LocalCluster({self.workers} workers)"

    def __enter__(self) -> Engine:
        on_interrupt(self)
        if self.in_process:
            return self
        if self.scheduler:
            _probe(self.scheduler)
        try:
            with interrupts_deferred():  # a cluster cut midway start cannot be closed
                self._connect()
        except (OSError, TimeoutError, RuntimeError) as exc:
            # RuntimeError: a worker process that failed to start, e.g. from a script
            # without the ``if __name__ == "__main__":`` guard that process spawning needs
            self._stack.close()
            raise EngineError(f"cannot start or reach the Dask scheduler "
                              f"({self.describe()}): {exc}") from None
        except KeyboardInterrupt:
            self._quiet_shutdown()
            raise
        return self

    def _connect(self) -> None:
        import dask
        from distributed import Client, LocalCluster

        if self.scheduler:
            self.client = self._stack.enter_context(
                Client(self.scheduler, timeout=_CONNECT_TIMEOUT))
            self.client.wait_for_workers(1, timeout=60)
            return
        from .processes import inherited_environment, start_config

        # the nannies pass it on; set for the engine's life (see the constant)
        self._stack.enter_context(dask.config.set(LOCAL_WORKER_CONFIG))
        self._stack.enter_context(dask.config.set(start_config(self.preload)))
        own = os.environ.get("PYTHONWARNINGS")
        self._stack.enter_context(dask.config.set({
            "distributed.nanny.pre-spawn-environ.PYTHONWARNINGS":
                f"{own},{SCRATCH_WARNING}" if own else SCRATCH_WARNING}))
        with warnings.catch_warnings():  # the scheduler's and nannies' folders, made here
            warnings.filterwarnings("ignore", "Creating scratch directories", UserWarning)
            cluster = self._stack.enter_context(LocalCluster(
                n_workers=self.workers, threads_per_worker=1, processes=True,
                host="127.0.0.1", dashboard_address="127.0.0.1:0",
                env=inherited_environment(),
                # a task that failed for good is this process's one line to say
                silence_logs=logging.CRITICAL))
        self._cluster = cluster
        self.client = self._stack.enter_context(Client(cluster))

    def __exit__(self, kind, error, trace) -> None:
        if kind is not None and issubclass(kind, KeyboardInterrupt):
            self._quiet_shutdown()
        else:
            try:
                self._stack.close()
            except AssertionError as exc:
                if _NOT_STARTED not in str(exc) or self._cluster is None:
                    raise
                # the work is done; a worker that died was being started again: close
                # the cluster once more, which ends the process now started
                with contextlib.suppress(Exception):
                    self._cluster.close(timeout=10)
        self._cluster = None
        self._fmus.clear()
        self.client = None

    def stop(self) -> None:
        """Cancel every task submitted and not yet back (Ctrl-C; any thread may call it).

        The batches waiting on them raise :class:`Interrupted`.
        """
        # taken out of the registry: a batch sends again only what Dask cancelled itself
        client, live = self.client, [self._live.pop(k, None) for k in list(self._live)]
        live = [f for f in live if f is not None]
        if client is not None and live:
            client.cancel(live)

    def _quiet_shutdown(self) -> None:
        """Close the client and the cluster after Ctrl-C with nothing on stderr.

        Tasks cancelled midway and workers closed while they run make Dask log errors
        and CancelledError chains: the command's one line says what happened instead.
        """
        loggers = [logging.getLogger(n) for n in ("distributed", "tornado", "asyncio")]
        levels = [log.level for log in loggers]
        for log in loggers:
            log.setLevel(logging.CRITICAL + 1)
        try:
            with contextlib.suppress(Exception):
                self.stop()
            with contextlib.suppress(Exception):
                self._stack.close()
        finally:
            for log, level in zip(loggers, levels):
                log.setLevel(level)

    def threads(self) -> int:
        """Worker threads in the cluster now (1 in process)."""
        if self.in_process:
            return 1
        info = self.client.scheduler_info(n_workers=-1)["workers"]
        return sum(w.get("nthreads", 1) for w in info.values()) or 1

    def register_fmu(self, fmu: str | Path) -> FmuOnWorkers | FmuHere:
        """Make the FMU available where tasks run, once per engine; returns its handle.

        On Dask the FMU's bytes go to every worker, present and future, which writes its
        own copy (a worker never needs this machine's file system); in process the
        handle holds a :class:`WorkerContext` on ``fmu`` itself. Tasks get the handle as
        an argument and call ``handle.context()``.
        """
        key = str(Path(fmu).resolve())
        if key in self._fmus:
            return self._fmus[key]
        if self.in_process:
            context = WorkerContext(fmu)
            self._stack.callback(context.close)
            handle: FmuOnWorkers | FmuHere = FmuHere(context)
        else:
            data = Path(fmu).read_bytes()
            digest = hashlib.sha256(data).hexdigest()
            from .plugin import PlantPlugin

            self.client.register_plugin(PlantPlugin(data, digest), name=plugin_name(digest))
            handle = FmuOnWorkers(plugin_name(digest))
        self._fmus[key] = handle
        return handle

    def stream(self, func: Callable, chunks: Iterable[tuple], *args, retries: int = 2,
               lost: Callable[[int, str], object] | None = None
               ) -> Iterator[tuple[int, object]]:
        """Submit ``func(chunk, *args)`` per chunk and yield ``(index, result)`` as each ends.

        Results come in completion order (in process: in order, as each is computed), each
        index once. A worker that dies mid-task makes Dask run the task again. A task that
        raises is retried ``retries`` times, then the remaining tasks are cancelled and
        :class:`TaskFailed` raised. A chunk of several items whose every worker died is
        run again one item per task (``func`` then returns one entry per item, in a list),
        so that only the item that ends its process is lost: its entry is its entry in
        ``lost(index, reason)``. A chunk of one item whose every worker died is
        ``lost(index, reason)``; without ``lost``, either raises :class:`TaskFailed`.
        :class:`ClusterLost` ends a batch the cluster can no longer finish (no worker
        left, or no result while the workers idle, for a minute), after the results it
        gave.
        """
        if self.in_process:
            for index, chunk in enumerate(chunks):
                check_interrupt()  # Ctrl-C on another thread: stop between tasks
                yield index, func(chunk, *args)
            return
        from .batch import run_batch

        yield from run_batch(self.client, func, list(chunks), args, retries, lost,
                             self._live)

    def map(self, func: Callable, items: Sequence, *args,
            progress: Callable[[int, int], None] | None = None,
            lost: Callable[[object, str], object] | None = None) -> list:
        """``[func(item, *args) for item in items]`` on the cluster, one task each, in order.

        ``progress(done, total)`` is called as each result arrives. ``lost(item, reason)``,
        when given, is the result of an item whose every worker died (see :meth:`stream`).
        """
        out: list = [None] * len(items)
        done = 0
        on_lost = None if lost is None else (lambda i, reason: (lost(items[i], reason),))
        for index, result in self.stream(_call_each, [(i,) for i in items], func, *args,
                                         lost=on_lost):
            out[index] = result[0]
            done += 1
            if progress is not None:
                progress(done, len(items))
        return out


@contextlib.contextmanager
def engine_for(engine: Engine | None, workers: int = 2, scheduler: str | None = None,
               tasks: int | None = None) -> Iterator[Engine]:
    """``engine`` itself (left open for its owner), or a new :meth:`Engine.for_batch`."""
    if engine is not None:
        yield engine
        return
    with Engine.for_batch(workers, scheduler, tasks) as own:
        yield own


def _call_each(chunk: tuple, func: Callable, *args) -> list:
    return [func(item, *args) for item in chunk]
