"""Benchmark of the sweep engine: runs/s on 1 and 2 workers, overhead against a plain loop, scheduler cost per task."""

from __future__ import annotations

import argparse
import math
import shutil
import tempfile
import time
from pathlib import Path

from scara_cosim.fmi.build import fmu_path
from scara_cosim.engine.cluster import STEP_COST, Engine, chunk_size, split
from scara_cosim.engine.worker import WorkerContext
from scara_cosim.sweep.execute import RunSetup, run_chunk, run_point
from scara_cosim.sweep.plan import plan_runs
from scara_cosim.sweep.spec import parse_spec
from scara_cosim.sweep.store import RunStore

__all__ = ["bench_spec", "plain_loop", "engine_run", "task_cost", "main"]

SPEC = """
name = "bench"
controllers = ["pd"]
samples = {samples}
seed = 1
t_end = {t_end}
[uncertain.fc1]
distribution = "uniform"
low = 0.8
high = 1.2
[uncertain.M22_0]
distribution = "uniform"
low = 0.8
high = 1.2
"""


def bench_spec(samples: int, t_end: float):
    """A PD sweep of ``samples`` runs of ``t_end`` s under uncertain friction and inertia."""
    return parse_spec(SPEC.format(samples=samples, t_end=t_end))


def plain_loop(spec, fmu: str, folder: Path) -> float:
    """Seconds for the runs one after the other in this process, stored like the engine."""
    setup, context = RunSetup.from_spec(spec), WorkerContext(fmu)
    store = RunStore(folder, spec)
    try:
        context.plant()
        context.reference(spec.t_end, spec.dts[0])  # warm, as a worker is after its first run
        t0 = time.perf_counter()
        store.write([run_point(setup, p, context) for p in plan_runs(spec)])
        return time.perf_counter() - t0
    finally:
        context.close()


def engine_run(spec, fmu: str, folder: Path, workers: int) -> dict:
    """Seconds to start a LocalCluster, run and store every run (streamed), and stop it."""
    setup, points = RunSetup.from_spec(spec), plan_runs(spec)
    store = RunStore(folder, spec)
    t0 = time.perf_counter()
    with Engine(workers) as engine:
        handle = engine.register_fmu(fmu)
        # warm every worker (FMU extraction, imports, first reference) outside the timing
        engine.client.run(_warm, handle.plugin, spec.t_end, spec.dts[0])
        t1 = time.perf_counter()
        size = chunk_size(len(points), spec.t_end / spec.dts[0] * STEP_COST, engine.threads())
        for _, rows in engine.stream(run_chunk, split(points, size), setup, handle):
            store.write(rows)
        t2 = time.perf_counter()
    t3 = time.perf_counter()
    return {"startup": t1 - t0, "runs": t2 - t1, "shutdown": t3 - t2, "chunk": size}


def _warm(plugin: str, t_end: float, dt: float, dask_worker=None) -> None:
    from scara_cosim.engine.worker import worker_context

    context = worker_context(plugin, dask_worker)
    context.plant()
    context.reference(t_end, dt)


def _nothing(chunk):
    return chunk


def task_cost(workers: int, n_tasks: int) -> float:
    """Seconds per task of the scheduler round trip, from ``n_tasks`` tasks that do nothing."""
    with Engine(workers) as engine:
        list(engine.stream(_nothing, [(i,) for i in range(50)]))  # warm
        t0 = time.perf_counter()
        for _ in engine.stream(_nothing, [(i,) for i in range(n_tasks)]):
            pass
        return (time.perf_counter() - t0) / n_tasks


def _estimate(run_s: float, per_task: float) -> str:
    runs, workers = 10_000, 100
    size = chunk_size(runs, run_s, workers)
    tasks = math.ceil(runs / size)
    compute = math.ceil(tasks / workers) * size * run_s
    busy = tasks * per_task / compute  # fraction of the time the scheduler is handing out
    verdict = ("so the scheduler keeps up" if busy < 0.5 else
               f"close to its limit: --chunk-size {math.ceil(size * busy / 0.1)} would bring "
               "it to 10 %")
    return (f"estimate, 10,000 runs of {run_s:.3g} s over {workers} single-thread workers: "
            f"{size} run(s) per task, {tasks} tasks, about {compute:.0f} s of wall time for the "
            f"runs; at {per_task * 1e3:.2f} ms per task (measured here) the scheduler is busy "
            f"{100 * busy:.0f} % of that time, {verdict}; each worker loses one round trip per "
            f"task ({100 * per_task / (size * run_s):.2f} % of a task)")


def _best(measure, repeat: int):
    """The fastest of ``repeat`` measurements: on a shared machine, the least disturbed."""
    return min((measure() for _ in range(repeat)), key=lambda r: r if isinstance(r, float)
               else r["runs"])


def main(argv=None) -> None:
    """Print the benchmark lines."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=40, help="runs per measurement (default 40)")
    ap.add_argument("--t-end", type=float, default=13.0, help="length of a run in s (13)")
    ap.add_argument("--tasks", type=int, default=2000, help="no-op tasks for the task cost")
    ap.add_argument("--repeat", type=int, default=3, help="keep the fastest of N (default 3)")
    args = ap.parse_args(argv)
    fmu = str(fmu_path())
    spec = bench_spec(args.runs, args.t_end)
    tmp = Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    count = iter(range(10**6))
    try:
        loop = _best(lambda: plain_loop(spec, fmu, tmp / f"loop{next(count)}"), args.repeat)
        print(f"plain loop: {args.runs} runs of {args.t_end:g} s in {loop:.2f} s, "
              f"{args.runs / loop:.2f} runs/s ({loop / args.runs:.3f} s per run); fastest of "
              f"{args.repeat}")
        rates = {}
        for workers in (1, 2):
            r = _best(lambda: engine_run(spec, fmu, tmp / f"w{next(count)}", workers),
                      args.repeat)
            rates[workers] = args.runs / r["runs"]
            print(f"engine, {workers} worker(s): {rates[workers]:.2f} runs/s "
                  f"({r['runs']:.2f} s for the runs, chunks of {r['chunk']}; cluster start "
                  f"{r['startup']:.2f} s, stop {r['shutdown']:.2f} s)")
            if workers == 1:
                print(f"engine overhead against the plain loop, 1 worker: "
                      f"{100 * (r['runs'] - loop) / loop:+.1f} % (goal < 5 %)")
        print(f"speed-up 2 workers / 1 worker: {rates[2] / rates[1]:.2f} (goal >= 1.8)")
        per_task = _best(lambda: task_cost(2, args.tasks), args.repeat)
        print(f"scheduler round trip per task (2 workers, {args.tasks} no-op tasks): "
              f"{per_task * 1e3:.2f} ms")
        print(_estimate(130.0 / 1e-3 * STEP_COST, per_task))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
