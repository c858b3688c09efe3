"""Benchmark of the sweep engine: runs/s on 1 and 2 workers, overhead against a plain loop, scheduler cost per task."""

from __future__ import annotations

import argparse
import math
import os
import shutil
import statistics
import tempfile
import time
import uuid
from pathlib import Path

from scara_cosim.engine import Engine, WorkerContext
from scara_cosim.engine.cluster import STEP_COST, chunk_size, split
from scara_cosim.fmi import fmu_path
from scara_cosim.sweep import RunStore, SweepSetup, parse_spec, plan_runs
from scara_cosim.sweep.execute import run_chunk, run_point

__all__ = ["bench_spec", "plain_loop", "engine_run", "interleaved", "task_cost", "main"]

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
    setup, context = SweepSetup.from_spec(spec), WorkerContext(fmu)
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
    setup, points = SweepSetup.from_spec(spec), plan_runs(spec)
    store = RunStore(folder, spec)
    t0 = time.perf_counter()
    with Engine(workers) as engine:
        handle = engine.register_fmu(fmu)
        # warm every worker (FMU extraction, imports, first reference) outside the timing
        engine.client.run(_warm, handle.plugin, spec.t_end, spec.dts[0])
        t1 = time.perf_counter()
        size = chunk_size(len(points), spec.t_end / spec.dts[0] * STEP_COST, engine.threads())
        inside = 0.0
        for _, (rows, seconds) in engine.stream(_timed_chunk, split(points, size), setup,
                                                handle):
            store.write(rows)
            inside += seconds
        t2 = time.perf_counter()
    t3 = time.perf_counter()
    return {"startup": t1 - t0, "runs": t2 - t1, "shutdown": t3 - t2, "chunk": size,
            "inside": inside}


def _timed_chunk(points, setup, handle):
    """The sweep's task, and the seconds it spent running (this function is sent by
    value: the workers need not import the benchmark)."""
    t0 = time.perf_counter()
    rows = run_chunk(points, setup, handle)
    return rows, time.perf_counter() - t0


def _warm(plugin: str, t_end: float, dt: float, dask_worker=None) -> None:
    # the task's modules too: the plain loop's process has them imported already
    import scara_cosim.sweep.execute  # noqa: F401
    from scara_cosim.engine import worker_context

    context = worker_context(plugin, dask_worker)
    context.plant()
    context.reference(t_end, dt)


def interleaved(spec, fmu: str, rounds: int) -> tuple[list[float], list[float]]:
    """Seconds per round for the same runs in this process and as one task on a 1-worker
    engine, back to back and in turns first, so that the machine's drifts in speed hit
    both alike (nothing is stored on either side)."""
    setup, points = SweepSetup.from_spec(spec), tuple(plan_runs(spec))
    context = WorkerContext(fmu)
    local, remote = [], []
    try:
        context.plant()
        context.reference(spec.t_end, spec.dts[0])
        with Engine(1) as engine:
            handle = engine.register_fmu(fmu)
            engine.client.run(_warm, handle.plugin, spec.t_end, spec.dts[0])
            for i in range(rounds):
                for here in ((True, False) if i % 2 == 0 else (False, True)):
                    t0 = time.perf_counter()
                    if here:
                        [run_point(setup, p, context) for p in points]
                    else:
                        list(engine.stream(run_chunk, [points], setup, handle))
                    (local if here else remote).append(time.perf_counter() - t0)
    finally:
        context.close()
    return local, remote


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


def _cpu_seconds() -> tuple[float, float] | None:
    """(busy CPU seconds of the whole machine, CPU seconds of this process and its
    reaped children), or None where /proc/stat is missing."""
    try:
        ticks = [int(v) for v in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:9]]
    except (OSError, ValueError):
        return None
    hz = os.sysconf("SC_CLK_TCK")
    t = os.times()
    # everything but idle and iowait: user, nice, system, irq, softirq, steal
    return ((sum(ticks) - ticks[3] - ticks[4]) / hz,
            t.user + t.system + t.children_user + t.children_system)


def _gauged(measure):
    """``measure()`` and the share of the machine's CPUs other processes used meanwhile."""
    before, t0 = _cpu_seconds(), time.perf_counter()
    result = measure()
    after, wall = _cpu_seconds(), time.perf_counter() - t0
    if before is None or after is None:
        return result, None
    foreign = (after[0] - before[0]) - (after[1] - before[1])
    return result, max(0.0, foreign) / (wall * (os.cpu_count() or 1))


def _fastest(measurements: list) -> tuple:
    """The least disturbed of ``(result, share)`` measurements: the shortest run time."""
    return min(measurements, key=lambda r: r[0] if isinstance(r[0], float) else r[0]["runs"])


def _best(measure, repeat: int):
    """The fastest of ``repeat`` measurements (on a shared machine, the least disturbed),
    with the share of the CPUs that other processes used during it."""
    return _fastest([_gauged(measure) for _ in range(repeat)])


def _paired(spec, fmu: str, tmp: Path, repeat: int) -> list[tuple]:
    """The plain loop and the 1-worker engine measured alternately, so that a change in
    the machine's load hits both, and in turns first (the order alone moved the pairs by
    10 % on this machine): one ``(loop, engine)`` pair of measurements per repeat."""
    def loop():
        return _gauged(lambda: plain_loop(spec, fmu, tmp / f"loop-{uuid.uuid4().hex}"))

    def engine():
        return _gauged(lambda: engine_run(spec, fmu, tmp / f"w1-{uuid.uuid4().hex}", 1))

    pairs = []
    for i in range(repeat):
        first, second = (loop, engine) if i % 2 == 0 else (engine, loop)
        a, b = first(), second()
        pairs.append((a, b) if first is loop else (b, a))
    return pairs


def _print_engine(workers: int, rate: float, r: dict, share) -> None:
    print(f"engine, {workers} worker(s): {rate:.2f} runs/s ({r['runs']:.2f} s for the runs, "
          f"chunks of {r['chunk']}; cluster start {r['startup']:.2f} s, stop "
          f"{r['shutdown']:.2f} s{_load(share)})")


def _load(share) -> str:
    return "" if share is None else f"; other processes used {100 * share:.0f} % of the CPUs"


def main(argv=None) -> None:
    """Print the benchmark lines."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=40, help="runs per measurement (default 40)")
    ap.add_argument("--t-end", type=float, default=13.0, help="length of a run in s (13)")
    ap.add_argument("--tasks", type=int, default=2000, help="no-op tasks for the task cost")
    ap.add_argument("--repeat", type=int, default=5,
                    help="measurements of each kind, the fastest kept (default 5)")
    ap.add_argument("--rounds", type=int, default=20,
                    help="rounds of the interleaved overhead measurement (default 20)")
    ap.add_argument("--interleaved-runs", type=int, default=20,
                    help="runs per round of the interleaved measurement (default 20)")
    args = ap.parse_args(argv)
    fmu = str(fmu_path())
    spec = bench_spec(args.runs, args.t_end)
    tmp = Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    try:
        pairs = _paired(spec, fmu, tmp, args.repeat)
        loop, r1 = _fastest([p for p, _ in pairs]), _fastest([e for _, e in pairs])
        overheads = [(e[0]["runs"] - p[0]) / p[0] for p, e in pairs]
        print(f"plain loop: {args.runs} runs of {args.t_end:g} s in {loop[0]:.2f} s, "
              f"{args.runs / loop[0]:.2f} runs/s ({loop[0] / args.runs:.3f} s per run); "
              f"fastest of {args.repeat}{_load(loop[1])}")
        rates = {1: args.runs / r1[0]["runs"]}
        _print_engine(1, rates[1], *r1)
        print(f"engine overhead against the plain loop, 1 worker: median "
              f"{100 * statistics.median(overheads):+.1f} % of {args.repeat} pairs, each first in turn "
              f"({', '.join(f'{100 * o:+.1f}' for o in overheads)} %), fastest against "
              f"fastest {100 * (r1[0]['runs'] - loop[0]) / loop[0]:+.1f} % (goal < 5 %; "
              f"identical runs differ by up to 15 % on a shared virtual machine)")
        own = [(e[0]["runs"] - e[0]["inside"]) / e[0]["inside"] for _, e in pairs]
        print(f"engine's own cost, 1 worker (wall time of the runs against the time spent "
              f"inside the tasks: scheduling, transfer, storing): median "
              f"{100 * statistics.median(own):+.2f} % "
              f"({', '.join(f'{100 * o:+.2f}' for o in own)} %)")
        local, remote = interleaved(bench_spec(args.interleaved_runs, args.t_end), fmu,
                                    args.rounds)
        ratios = [r / h - 1.0 for h, r in zip(local, remote)]
        print(f"engine overhead, interleaved: {args.rounds} rounds of {args.interleaved_runs} "
              f"runs here and as one task on 1 worker, back to back: total "
              f"{100 * (sum(remote) / sum(local) - 1.0):+.1f} %, median of the rounds "
              f"{100 * statistics.median(ratios):+.1f} % (goal < 5 %)")
        r2 = _best(lambda: engine_run(spec, fmu, tmp / f"w2-{uuid.uuid4().hex}", 2),
                   args.repeat)
        rates[2] = args.runs / r2[0]["runs"]
        _print_engine(2, rates[2], *r2)
        print(f"speed-up 2 workers / 1 worker: {rates[2] / rates[1]:.2f} (goal >= 1.8)")
        per_task, share = _best(lambda: task_cost(2, args.tasks), args.repeat)
        print(f"scheduler round trip per task (2 workers, {args.tasks} no-op tasks): "
              f"{per_task * 1e3:.2f} ms{_load(share)}")
        print(_estimate(130.0 / 1e-3 * STEP_COST, per_task))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
