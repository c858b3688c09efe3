"""One batch on a Dask cluster: each result fetched on its own, a chunk whose workers died retried item by item, a cluster without workers or progress ended in bounded time.

Imported only when a batch runs on Dask (``Engine.stream``). Why not
``distributed.as_completed(with_results=True)``: when the worker holding a finished
task's result dies before the result is fetched, Dask computes the task again, and if
that fails, as_completed's fetch raises inside its own callback and never reports the
future: the loop waits for ever (distributed 2026.11, client.py ``_track_future``).
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import threading
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import CancelledError  # what distributed's wait() raises

from .errors import ClusterLost, TaskFailed, lost_worker_reason
from .interrupts import Interrupted, check_interrupt, interrupt_requested

__all__ = ["Piece", "stalled_after", "run_batch"]

#: Seconds between two looks at the cluster while no result arrives.
POLL_SECONDS = 1.0
#: Seconds one result may take to come from the scheduler once its task has finished.
GATHER_SECONDS = 120.0
#: Seconds without any worker, or without a result while every worker idles, after which
#: a batch ends, unless Dask's ``distributed.scheduler.no-workers-timeout`` says otherwise.
#: A worker that dies comes back in a second or two; a minute is lost for good.
DEFAULT_STALL_SECONDS = 60.0
_RPC_SECONDS = 10.0  # one question to the scheduler
_ENDED = ("finished", "error", "cancelled")  # a future's states once its task ended
#: Times a task that Dask cancelled on its own (no Ctrl-C, no cancel of ours) is sent again.
#: When every worker holding a finished result dies, the scheduler may forget the key
#: rather than compute it again, and the client then sees the future cancelled: the task
#: itself did nothing wrong, so it goes out again under a new key.
RESENDS = 3


@dataclasses.dataclass(frozen=True)
class Piece:
    """What one task runs: chunk ``index`` of the batch, or (``position`` set) one item of
    a chunk that is retried item by item."""

    index: int
    position: int | None
    items: tuple


def stalled_after() -> float:
    """Seconds after which a batch without workers or progress ends (see
    :data:`DEFAULT_STALL_SECONDS`)."""
    import dask
    from dask.utils import parse_timedelta

    value = dask.config.get("distributed.scheduler.no-workers-timeout", None)
    return DEFAULT_STALL_SECONDS if value is None else float(parse_timedelta(value))


class _Watch:
    """Ends a batch that can no longer finish: no worker, a scheduler that does not answer,
    or idle workers while results are missing, each for :func:`stalled_after` seconds."""

    def __init__(self, client) -> None:
        self.client, self.limit = client, stalled_after()
        self.progress = self.workers_seen = self.answered = time.monotonic()

    def delivered(self) -> None:
        self.progress = time.monotonic()

    def check(self, unfinished: int) -> None:
        now = time.monotonic()
        try:
            processing = self.client.sync(self.client.scheduler.processing,
                                          callback_timeout=_RPC_SECONDS)
        except (OSError, TimeoutError) as exc:  # CommClosedError is an OSError
            if now - self.answered > self.limit:
                raise ClusterLost(f"the Dask scheduler has not answered for {self.limit:g} s "
                                  f"({type(exc).__name__}); {unfinished} task(s) unfinished"
                                  ) from None
            return
        self.answered = now
        if processing:
            self.workers_seen = now
        elif now - self.workers_seen > self.limit:
            raise ClusterLost(f"no Dask worker left for {self.limit:g} s; {unfinished} "
                              "task(s) unfinished")
        if processing and not any(processing.values()) and now - self.progress > self.limit:
            raise ClusterLost(f"the Dask scheduler gave no result for {self.limit:g} s while "
                              f"its {len(processing)} worker(s) idled; {unfinished} task(s) "
                              "unfinished")


class _Threads:
    """The worker threads of a cluster, asked again only after a worker joined or left
    (the scheduler's events say so before the results that follow them): one question
    per result would cost short tasks a fifth of their time on a busy machine."""

    def __init__(self, client) -> None:
        self.client, self.count, self.batches = client, None, 0
        client.subscribe_topic("all", self._event)

    def _event(self, event) -> None:
        _, message = event
        if isinstance(message, dict) and message.get("action") in ("add-worker", "remove-worker"):
            self.count = None

    def close(self) -> None:
        # before the client closes: the scheduler would log a traceback for each event
        # it can no longer send
        with contextlib.suppress(ValueError, OSError, RuntimeError):
            self.client.unsubscribe_topic("all")

    def now(self) -> int:
        count = self.count
        if count is None:
            try:
                cores = self.client.sync(self.client.scheduler.ncores,
                                         callback_timeout=_RPC_SECONDS)
            except (OSError, TimeoutError):
                return 0  # asked again at the next result or look (the watch bounds it)
            self.count = count = sum(cores.values())
        return count


_THREADS: dict[int, _Threads] = {}  # id(client) -> its _Threads, while batches run on it
_THREADS_LOCK = threading.Lock()


@contextlib.contextmanager
def _threads_of(client) -> Iterator[_Threads]:
    """``client``'s :class:`_Threads`, one subscription shared by the batches that run
    on it at once, ended with the last of them."""
    with _THREADS_LOCK:
        threads = _THREADS.get(id(client))
        if threads is None:
            threads = _THREADS[id(client)] = _Threads(client)
        threads.batches += 1
    try:
        yield threads
    finally:
        with _THREADS_LOCK:
            threads.batches -= 1
            if not threads.batches:
                del _THREADS[id(client)]
                threads.close()


class _Tasks:
    """The tasks of one batch: those waiting here, and those out on the cluster by key.

    No more tasks are out than the cluster has worker threads, so that none waits on a
    worker behind another. A worker's death then counts against the task it ran alone:
    Dask counts it against every task the worker held, and fails as KilledWorker, after
    4 deaths, a task that only waited behind tasks that end their process. (The local
    cluster's worker-saturation of 1.0 does the same for large batches; Dask places a
    batch of fewer tasks than twice the threads at once, whatever the saturation.)
    """

    def __init__(self, client, threads: _Threads, func: Callable, args: tuple,
                 retries: int, registry: dict) -> None:
        self.client, self.threads = client, threads
        self.func, self.args, self.retries = func, args, retries
        self.token = uuid.uuid4().hex[:12]
        self.waiting: collections.deque[Piece] = collections.deque()
        self.live: dict[str, tuple[Piece, object]] = {}
        # the engine's futures out, by key: what Ctrl-C cancels from another thread
        self.registry = registry
        self.resent: collections.Counter[tuple] = collections.Counter()

    def unfinished(self) -> int:
        return len(self.waiting) + len(self.live)

    def refill(self) -> None:
        """Send waiting tasks out while fewer are running than there are threads."""
        if not self.waiting:
            return
        running = sum(f.status not in _ENDED for _, f in self.live.values())
        free = self.threads.now() - running
        while self.waiting and free > 0:
            piece = self.waiting.popleft()
            tail = "" if piece.position is None else f"-{piece.position:04d}"
            again = self.resent[(piece.index, piece.position)]
            tail += f"-r{again}" if again else ""
            key = f"scara-cosim-{self.token}-{piece.index:06d}{tail}"
            future = self.client.submit(self.func, piece.items, *self.args, pure=False,
                                        retries=self.retries, key=key)
            self.live[key] = (piece, future)
            self.registry[key] = future
            free -= 1

    def cancel(self) -> None:
        self.waiting.clear()
        for key in self.live:
            self.registry.pop(key, None)
        if self.live and self.client.status not in ("closing", "closed"):
            self.client.cancel([f for _, f in self.live.values()])
        self.live.clear()

    def _fetch(self, future) -> tuple[bool, object]:
        """(True, result) of a finished task, or (False, None) when its result went with
        its worker (Dask computes it again) or the scheduler is slow to give it."""
        try:
            reply = self.client.sync(self.client.scheduler.gather, keys=[future.key],
                                     callback_timeout=GATHER_SECONDS)
        except (OSError, TimeoutError):
            reply = {"status": "error"}
        if reply["status"] == "OK":
            return True, reply["data"][future.key]
        time.sleep(0.1)  # the scheduler's word that the result is lost is on its way
        return False, None

    def _ended(self) -> list:
        return [f for _, f in self.live.values() if f.status in _ENDED]

    def _wait(self) -> list:
        """The tasks that ended, after waiting at most :data:`POLL_SECONDS` for one."""
        from distributed import wait

        ended = self._ended()
        if ended:
            return ended
        if not self.live:
            time.sleep(POLL_SECONDS)  # nothing out: no thread to run it on
            return []
        try:
            wait([f for _, f in self.live.values()], timeout=POLL_SECONDS,
                 return_when="FIRST_COMPLETED")
        except (TimeoutError, CancelledError):  # a cancelled task: reported by the caller
            pass
        return self._ended()

    def outcomes(self) -> Iterator[tuple[Piece, bool, object]]:
        """``(piece, True, result)`` or ``(piece, False, exception)`` as each task ends;
        pieces sent while this runs (:meth:`send`) are waited for too.

        Raises
        ------
        ClusterLost
            If the cluster can no longer finish the batch (:class:`_Watch`).
        """
        watch = _Watch(self.client)
        while self.waiting or self.live:
            check_interrupt()  # Ctrl-C: Engine.stop() cancels what is out, this stops the rest
            self.refill()
            delivered = False
            for future in self._wait():
                self.refill()  # the next task goes out before this result is fetched
                piece = self.live[future.key][0]
                if future.status == "finished":
                    ok, value = self._fetch(future)
                    if not ok:
                        continue  # still live: its result comes again
                elif future.status == "error":
                    ok, value = False, future.exception()
                elif self._resend(piece, future.key):
                    continue
                else:
                    ok, value = False, CancelledError(f"{future.key} was cancelled")
                del self.live[future.key]
                self.registry.pop(future.key, None)
                delivered = True
                watch.delivered()
                yield piece, ok, value
            if not delivered:
                watch.check(self.unfinished())

    def _resend(self, piece: Piece, key: str) -> bool:
        """Send again a task Dask cancelled on its own (:data:`RESENDS`); False after
        Ctrl-C, for a task :meth:`Engine.stop` cancelled, or once its resends are spent."""
        if (interrupt_requested.is_set() or key not in self.registry  # Engine.stop()'s
                or self.resent[(piece.index, piece.position)] >= RESENDS):
            return False
        self.resent[(piece.index, piece.position)] += 1
        del self.live[key]
        self.registry.pop(key, None)
        self.waiting.appendleft(piece)
        return True

    def send(self, piece: Piece) -> None:
        """Queue ``piece``; it goes out when a thread is free."""
        self.waiting.append(piece)


def run_batch(client, func: Callable, chunks: Sequence[tuple], args: tuple, retries: int,
              lost: Callable[[int, str], object] | None, registry: dict
              ) -> Iterator[tuple[int, object]]:
    """``Engine.stream`` on Dask: ``(index, func(chunks[index], *args))`` as each ends.

    A chunk of several items whose workers all died (Dask's KilledWorker) is run again
    one item per task, so that only the item that ends its process is lost; the chunk's
    result is then the list of its items' results, and a lost item's entry is its entry
    in ``lost(index, reason)`` (one entry per item, like ``func``'s result). A chunk of
    one item whose workers died is ``lost(index, reason)``, or :class:`TaskFailed`
    without ``lost``; so is a task that raised on every try. ``registry`` holds the futures
    out, by key, for the engine to cancel at Ctrl-C; the batch then raises
    :class:`~scara_cosim.engine.interrupts.Interrupted`.
    """
    with _threads_of(client) as threads:
        yield from _assembled(_Tasks(client, threads, func, args, retries, registry), chunks,
                              retries, lost)


def _assembled(tasks: _Tasks, chunks: Sequence[tuple], retries: int,
               lost: Callable[[int, str], object] | None) -> Iterator[tuple[int, object]]:
    """The results of :func:`run_batch`, each chunk's once, split chunks put together."""
    parts: dict[int, dict[int, object]] = {}
    try:
        for index, chunk in enumerate(chunks):
            tasks.send(Piece(index, None, tuple(chunk)))
        for piece, ok, value in tasks.outcomes():
            if not ok:
                if isinstance(value, CancelledError) and interrupt_requested.is_set():
                    raise Interrupted
                if type(value).__name__ == "NoValidWorkerError":  # the scheduler's own bound
                    raise ClusterLost(f"no Dask worker left for {stalled_after():g} s; "
                                      f"{tasks.unfinished() + 1} task(s) unfinished")
                reason = lost_worker_reason(value)
                if reason is None:
                    detail = f"{type(value).__name__}: {value} (after {retries} retries)"
                    raise TaskFailed(piece.index, detail)
                if piece.position is None and len(piece.items) > 1:
                    parts[piece.index] = {}
                    for position, item in enumerate(piece.items):
                        tasks.send(Piece(piece.index, position, (item,)))
                    continue
                if lost is None:
                    raise TaskFailed(piece.index, reason)
                value = lost(piece.index, reason)
                if piece.position is not None:
                    value = [value[piece.position]]
            if piece.position is None:
                yield piece.index, value
                continue
            got = parts[piece.index]
            got[piece.position] = value[0]
            if len(got) == len(chunks[piece.index]):
                del parts[piece.index]
                yield piece.index, [got[p] for p in range(len(got))]
    finally:
        tasks.cancel()
