"""Benchmark of the embedded cluster's malloc setting: one batch of full-length runs on 2 workers, with Dask's MALLOC_TRIM_THRESHOLD_ and with it unset, interleaved.

    python benchmarks/bench_worker_memory.py [--repeats 3] [--runs 16]

Each repeat opens one cluster per setting in turn and times one batch on it after a
warm-up batch; the tasks report their own user and system time, so the cost shows where
it is paid. The runs are experiment 1 and 2 of the PD law at full length, whose signal
logs (28 and 56 MB) are what the setting decides the fate of.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import time

from scara_cosim.engine import Engine, cluster
from scara_cosim.fmi import fmu_path
from scara_cosim.study import ExperimentRun, experiment, run_task

__all__ = ["SETTING", "timed_run", "one_batch", "main"]

#: The config key under test (scara_cosim.engine.cluster.LOCAL_WORKER_CONFIG).
SETTING = "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_"


def timed_run(task: ExperimentRun, fmu) -> tuple[float, float]:
    """One run on the worker's plant; its (user, system) CPU seconds."""
    before = resource.getrusage(resource.RUSAGE_SELF)
    run_task(task, fmu.context().plant())
    after = resource.getrusage(resource.RUSAGE_SELF)
    return after.ru_utime - before.ru_utime, after.ru_stime - before.ru_stime


def one_batch(trim: bool, tasks: list[ExperimentRun], fmu: str) -> tuple[float, float, float]:
    """(wall, summed user, summed system) seconds of ``tasks`` on a fresh 2-worker cluster,
    Dask's trim threshold kept (``trim``) or unset, after one warm-up batch."""
    saved = dict(cluster.LOCAL_WORKER_CONFIG)
    if trim:
        cluster.LOCAL_WORKER_CONFIG.pop(SETTING, None)
    else:
        cluster.LOCAL_WORKER_CONFIG[SETTING] = None
    try:
        with Engine.for_batch(2) as engine:
            handle = engine.register_fmu(fmu)
            engine.map(timed_run, tasks, handle)
            start = time.perf_counter()
            times = engine.map(timed_run, tasks, handle)
            wall = time.perf_counter() - start
    finally:
        cluster.LOCAL_WORKER_CONFIG.clear()
        cluster.LOCAL_WORKER_CONFIG.update(saved)
        # the nannies set the variable in this process too, where the next cluster's
        # workers would inherit it
        if trim:
            os.environ.pop("MALLOC_TRIM_THRESHOLD_", None)
    return wall, sum(u for u, _ in times), sum(s for _, s in times)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--runs", type=int, default=16, help="runs per batch (half each)")
    args = parser.parse_args(argv)
    if "MALLOC_TRIM_THRESHOLD_" in os.environ:
        parser.error("MALLOC_TRIM_THRESHOLD_ is set in this environment; every worker would "
                     "inherit it, so unset it to compare the two settings")
    fmu = str(fmu_path())
    one, two = experiment(1), experiment(2)
    tasks = [ExperimentRun("pd", one.t_end) if i % 2 == 0 else
             ExperimentRun("pd", two.t_end, fp=20.0, t_perturb=two.t_perturb)
             for i in range(args.runs)]
    found: dict[bool, list] = {True: [], False: []}
    for _ in range(args.repeats):
        for trim in (True, False):
            found[trim].append(one_batch(trim, tasks, fmu))
    for trim, label in ((True, "Dask's MALLOC_TRIM_THRESHOLD_"), (False, "unset")):
        walls = [w for w, _, _ in found[trim]]
        print(f"{label:30s} wall min {min(walls):.2f} s, median {statistics.median(walls):.2f} s"
              f" (runs {', '.join(f'{w:.2f}' for w in walls)}); per batch user "
              f"{statistics.median(u for _, u, _ in found[trim]):.2f} s, system "
              f"{statistics.median(s for _, _, s in found[trim]):.2f} s")


if __name__ == "__main__":
    main()
