"""What the engine raises: a cluster out of reach, a task failed for good, a cluster that can no longer finish a batch."""

from __future__ import annotations

__all__ = ["EngineError", "TaskFailed", "ClusterLost", "lost_worker_reason"]


class EngineError(RuntimeError):
    """The cluster could not be reached or a task failed for good; the message says which."""


class TaskFailed(EngineError):
    """A task failed for good: it raised on every try, or every worker running it died.

    ``index`` is the task's place in the batch, ``reason`` why it failed; ``subject``
    names the task in the message (the caller knows what it was).
    """

    def __init__(self, index: int, reason: str, subject: str | None = None) -> None:
        super().__init__(f"{subject or f'task {index}'} failed: {reason}")
        self.index, self.reason, self.subject = index, reason, subject

    def __reduce__(self):  # copied and pickled with its own arguments
        return type(self), (self.index, self.reason, self.subject)


class ClusterLost(EngineError):
    """The cluster can no longer finish a batch: no worker left, a scheduler that stopped
    answering or stopped giving results (the message says which, and for how long).
    The results already given were given; the rest never will be."""


def lost_worker_reason(error: BaseException) -> str | None:
    """Why a failed task failed, when its workers died (Dask's KilledWorker), else None."""
    if type(error).__name__ != "KilledWorker":
        return None
    tries = getattr(error, "allowed_failures", None)
    times = f"{tries + 1} times" if isinstance(tries, int) else "again and again"
    return (f"the worker process running it died {times} (the controller or the plant "
            "ended the process; nothing of the run was kept)")
