"""Processes of a test's own (a Dask scheduler and its workers, a command to kill), cleaned up whatever happens."""

import contextlib
import os
import signal
import subprocess
import sys
import time

__all__ = ["start_process", "stop_process", "local_dask_cluster"]


def start_process(args, **kw) -> subprocess.Popen:
    """A process in a session of its own, so it and its children can be ended together."""
    return subprocess.Popen(args, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, **kw)


def stop_process(proc: subprocess.Popen) -> None:
    """End a process and its children (its own session); escalate to SIGKILL."""
    for sig, wait in ((signal.SIGTERM, 10), (signal.SIGKILL, 5)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(wait)
            time.sleep(0.2)
        except subprocess.TimeoutExpired:
            continue
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            return


@contextlib.contextmanager
def local_dask_cluster(folder, workers: int = 2, nanny: bool = True):
    """A connected ``distributed.Client`` of ``dask scheduler`` and ``workers`` ``dask
    worker`` processes (one thread each) on 127.0.0.1, on free ports, as a user starts
    them; every process is ended on exit. Without ``nanny`` a worker that dies is gone."""
    from distributed import Client

    info = folder / "scheduler.json"
    dask = [sys.executable, "-m", "dask"]
    procs = [start_process(dask + ["scheduler", "--host", "127.0.0.1", "--port", "0",
                                   "--dashboard-address", "127.0.0.1:0", "--scheduler-file",
                                   str(info)])]
    try:
        deadline = time.monotonic() + 60
        while not info.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        for i in range(workers):
            procs.append(start_process(dask + ["worker", "--scheduler-file", str(info),
                                               "--host", "127.0.0.1", "--nthreads", "1",
                                               "--no-dashboard", "--local-directory",
                                               str(folder / f"w{i}"), "--death-timeout", "60"]
                                       + ([] if nanny else ["--no-nanny"])))
        with Client(scheduler_file=str(info), timeout="30s") as client:
            client.wait_for_workers(workers, timeout=60)
            yield client
    finally:
        for proc in reversed(procs):
            stop_process(proc)
