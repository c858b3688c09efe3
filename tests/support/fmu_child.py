"""Runs a list of FMI calls on a fresh FMU instance in a child process with a time limit.

A call that hangs or crashes then fails one test instead of stopping the suite.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import time
from collections.abc import Mapping, Sequence

__all__ = ["CallResult", "ChildFailed", "run_calls"]


@dataclasses.dataclass(frozen=True)
class CallResult:
    """What one call did: its status (0 OK .. 3 Error), its value, time taken, log lines."""

    call: tuple
    status: int
    value: object
    seconds: float
    log: tuple[str, ...]


class ChildFailed(AssertionError):
    """The child process did not return within its time limit, or crashed."""


def _do(fmu, files, call):
    op, *args = call
    if op == "set":
        names = list(args[0])
        return fmu.setReal([files.vr[n] for n in names], [float(args[0][n]) for n in names])
    if op == "get":
        return fmu.getReal([files.vr[n] for n in args[0]])
    if op == "step":
        return fmu.doStep(currentCommunicationPoint=args[0], communicationStepSize=args[1])
    if op == "last_time":
        from fmpy.fmi2 import fmi2LastSuccessfulTime
        return fmu.getRealStatus(fmi2LastSuccessfulTime)
    return getattr(fmu, op)(*args)


def _child(fmu_path, kind, start_values, initialize, calls, queue):
    from support import fmu_util
    from fmpy.fmi1 import FMICallException

    files = fmu_util.open_fmu(fmu_path)
    rec = fmu_util.Recorder()
    fmu = fmu_util.instantiate(files, kind, start_values, recorder=rec, initialize=initialize)
    for call in calls:
        seen = len(rec.messages)
        start = time.perf_counter()
        status, value = 0, None
        try:
            value = _do(fmu, files, call)
        except FMICallException as err:
            status = err.status
        elapsed = time.perf_counter() - start
        log = tuple(m[2] for m in rec.messages[seen:])
        queue.put(CallResult(tuple(call), status, value, elapsed, log))
    fmu_util.free_instance(fmu)
    queue.put(None)


def run_calls(fmu_path, calls: Sequence[tuple], kind: str = "cs",
              start_values: Mapping[str, float] | None = None, initialize: bool = True,
              timeout: float = 20.0) -> list[CallResult]:
    """Instantiate (and initialise) the FMU in a child process and make ``calls`` in order.

    A call is ``("set", {name: value})``, ``("get", [names])``, ``("step", t, h)``,
    ``("last_time",)`` or ``(method, *args)`` of fmpy's instance. Raises
    :class:`ChildFailed` naming the calls that returned when the child does not finish
    within ``timeout`` seconds or dies.
    """
    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()
    proc = ctx.Process(target=_child, args=(str(fmu_path), kind, dict(start_values or {}),
                                             initialize, list(calls), queue))
    proc.start()
    results: list[CallResult] = []
    deadline = time.monotonic() + timeout
    while True:
        try:
            item = queue.get(timeout=0.1)
        except Exception:  # queue.Empty
            if proc.exitcode is not None:
                raise ChildFailed(f"the child died (exit code {proc.exitcode}) during "
                                  f"{calls[len(results)]!r}") from None
            if time.monotonic() > deadline:
                proc.kill()
                proc.join()
                raise ChildFailed(f"no return within {timeout} s: {calls[len(results)]!r} "
                                  f"after {len(results)} calls returned") from None
            continue
        if item is None:
            break
        results.append(item)
    proc.join(timeout=10)
    if proc.exitcode != 0:
        raise ChildFailed(f"child exit code {proc.exitcode} after {results!r}")
    return results
