"""Benchmark of the co-simulation master: µs per step per controller vs a bare FMI floor loop, and wall times."""

from __future__ import annotations

import argparse
import time

import numpy as np

from scara_cosim.control.registry import make_controller
from scara_cosim.fmi.build import fmu_path
from scara_cosim.fmi.co_simulation import Plant
from scara_cosim.sim.master import Master
from scara_cosim.study.experiments import ALL_CONTROLLERS, EXPERIMENTS, run_experiment
from scara_cosim.study.paper import PAPER_CONTROLLERS
from scara_cosim.study.robustness import FP_SEARCH_TOL, search_all

__all__ = ["floor_us_per_step", "master_us_per_step", "main"]


def floor_us_per_step(plant: Plant, torques: np.ndarray, dt: float = 1e-3) -> float:
    """µs per step of a loop making the master's FMI calls with precomputed torques."""
    plant.initialize()
    read_outputs, write_inputs, do_step = plant.step_calls()
    u = plant.inputs
    tau = torques.tolist()
    t0 = time.perf_counter()
    for k, (t1, t2) in enumerate(tau):
        read_outputs()
        u[0] = t1
        u[1] = t2
        write_inputs()
        do_step(k * dt, dt)  # as the master calls it
    return (time.perf_counter() - t0) / len(tau) * 1e6


def master_us_per_step(name: str, plant: Plant, t_end: float) -> tuple[float, np.ndarray]:
    """µs per step of the master's loop (reference precomputed, as in a run) and its torques."""
    master = Master(make_controller(name), t_end, plant=plant)
    try:
        master.start()
        t0 = time.perf_counter()
        master.run_until()
        elapsed = time.perf_counter() - t0
        res = master.result()
    finally:
        master.free()
    return elapsed / (len(res.log) - 1) * 1e6, res.log.torque[:-1]


def main(argv=None) -> None:
    """Print the benchmark table."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--t-end", type=float, default=20.0, help="length of the per-step runs")
    args = ap.parse_args(argv)
    path = str(fmu_path())
    plant = Plant(path)
    print(f"per-step cost over {args.t_end:g} s runs ({int(args.t_end / 1e-3)} steps, 1 ms):")
    floor = None
    for name in ALL_CONTROLLERS:
        loop, torques = min(master_us_per_step(name, plant, args.t_end) for _ in range(2))
        if floor is None:
            floor = min(floor_us_per_step(plant, torques) for _ in range(3))
            print(f"  floor (FMI calls only, precomputed torques): {floor:6.2f} µs/step")
        print(f"  {name:10s} master loop {loop:6.2f} µs/step  ({loop / floor:4.2f} x floor)")
    plant.close()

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
