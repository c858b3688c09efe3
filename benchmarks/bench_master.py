"""Benchmark of the co-simulation loops: µs per step per law, compiled and in Python, beside the FMU's own doStep in C."""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numba
import numpy as np

from scara_cosim.control.registry import make_controller
from scara_cosim.fmi.build import fmu_path
from scara_cosim.fmi.co_simulation import Plant
from scara_cosim.sim.master import Master, simulate
from scara_cosim.study.experiments import ALL_CONTROLLERS, EXPERIMENTS, run_experiment
from scara_cosim.study.paper import PAPER_CONTROLLERS
from scara_cosim.study.robustness import FP_SEARCH_TOL, search_all

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from fmi_harness import bench_harness  # noqa: E402  (the C importer of the FMU tests)

__all__ = ["harness_us_per_step", "replay_us_per_step", "master_us_per_step",
           "per_step_table", "main"]


def harness_us_per_step(path: str, n_steps: int) -> float:
    """µs of one doStep timed in C by the second importer (tests/fmi_harness.c): the floor."""
    return bench_harness(path, n_steps) / 1e3


@numba.njit
def _replay(get, set_, step, comp, vr, torques, dt, y, u):
    """The FMI calls of a run alone, with its torques given: get, set, doStep per step."""
    vr_in, vr_out, yp, up = vr[0:2].ctypes.data, vr[2:8].ctypes.data, y.ctypes.data, u.ctypes.data
    for k in range(torques.shape[0]):
        get(comp, vr_out, 6, yp)
        u[0] = torques[k, 0]
        u[1] = torques[k, 1]
        set_(comp, vr_in, 2, up)
        step(comp, k * dt, dt, 0)


def replay_us_per_step(plant: Plant, torques: np.ndarray, dt: float = 1e-3) -> float:
    """µs per step of the FMU calls alone along a run (FMI 2.0): the law's own floor."""
    b = plant.compiled_binding()
    f = b.functions
    vr = np.array((*b.vr_in, *b.vr_out), dtype=np.uint32)
    plant.initialize()
    y, u = np.zeros(6), np.zeros(2)
    t0 = time.perf_counter()
    _replay(f.get, f.set, f.step, b.component, vr, torques, dt, y, u)
    return (time.perf_counter() - t0) / len(torques) * 1e6


def master_us_per_step(name: str, plant: Plant, t_end: float, loop: str) -> float:
    """µs per step of the master's loop ``loop`` (reference precomputed, as in a run)."""
    master = Master(make_controller(name), t_end, plant=plant, loop=loop)
    try:
        master.start()
        t0 = time.perf_counter()
        master.run_until()
        elapsed = time.perf_counter() - t0
        n = len(master.result().log) - 1
    finally:
        master.free()
    return elapsed / n * 1e6


def per_step_table(path: str, t_end: float, rounds: int) -> dict[str, list[float]]:
    """Rounds of the floor, then every law compiled and in Python, interleaved."""
    plant = Plant(path)
    times: dict[str, list[float]] = {}
    n = int(round(t_end / 1e-3))
    torques = {}
    for name in ALL_CONTROLLERS:  # load numba and every compiled law before timing
        res = simulate(make_controller(name), t_end, plant=plant, loop="compiled")
        torques[name] = np.ascontiguousarray(res.log.torque[:-1])
    _replay_warm = replay_us_per_step(plant, torques["pd"][:10])
    del _replay_warm
    for _ in range(rounds):
        times.setdefault("floor", []).append(harness_us_per_step(path, n))
        for name in ALL_CONTROLLERS:
            times.setdefault(f"{name} replay", []).append(
                replay_us_per_step(plant, torques[name]))
            for loop in ("compiled", "python"):
                times.setdefault(f"{name} {loop}", []).append(
                    master_us_per_step(name, plant, t_end, loop))
    plant.close()
    return times


def main(argv=None) -> None:
    """Print the benchmark table."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--t-end", type=float, default=20.0, help="length of the per-step runs")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds (min, median)")
    ap.add_argument("--studies", action="store_true",
                    help="also time experiment 1 and the FP search on 2 workers")
    args = ap.parse_args(argv)
    path = str(fmu_path())
    times = per_step_table(path, args.t_end, args.rounds)
    floor = min(times["floor"])
    print(f"per-step cost over {args.t_end:g} s runs ({int(args.t_end / 1e-3)} steps of 1 ms), "
          f"{args.rounds} interleaved rounds, min / median in µs:")
    print(f"  {'doStep in C (harness)':28s} {floor:6.2f} / {statistics.median(times['floor']):6.2f}")
    print("  per law: the FMU calls alone along its run (replay), then the loops; x: over "
          "the harness's doStep")
    for name in ALL_CONTROLLERS:
        cells = []
        for loop in ("replay", "compiled", "python"):
            t = times[f"{name} {loop}"]
            cells.append(f"{loop} {min(t):5.2f} / {statistics.median(t):5.2f} "
                         f"({min(t) / floor:4.2f} x)")
        print(f"  {name:14s} " + "   ".join(cells))
    if not args.studies:
        return

    t0 = time.perf_counter()
    run_experiment(1, ALL_CONTROLLERS, workers=2, fmu=path)
    print(f"experiment 1, {len(ALL_CONTROLLERS)} controllers x {EXPERIMENTS[1].t_end:g} s, "
          "2 workers: "
          f"{time.perf_counter() - t0:.1f} s wall")
    t0 = time.perf_counter()
    run_experiment(1, PAPER_CONTROLLERS, workers=2, fmu=path)
    print(f"experiment 1, the paper's 4 controllers, 2 workers: {time.perf_counter() - t0:.1f} s wall")
    t0 = time.perf_counter()
    searches = search_all(PAPER_CONTROLLERS, workers=2, fmu=path)
    wall = time.perf_counter() - t0
    saved = sum(s.steps_saved for s in searches.values())
    run = sum(s.steps_simulated for s in searches.values())
    print(f"FP search (tol {FP_SEARCH_TOL:g}), 4 controllers, 2 workers: {wall:.1f} s wall")
    for n, s in searches.items():
        print(f"  {n:5s} FP {s.fp_tolerated} in {len(s.evaluations)} candidates, "
              f"{s.wall_time:.1f} s, snapshot saved {s.steps_saved} steps")
    print(f"snapshot at {EXPERIMENTS[2].t_perturb:g} s: {run} steps simulated, {saved} saved "
          f"({saved / (run + saved):.0%} of a search without it)")


if __name__ == "__main__":
    main()
