"""Benchmark of the co-simulation loops: µs per step per law, compiled and in Python, beside the FMU's own doStep timed in C along the same run."""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from scara_cosim.control import make_controller
from scara_cosim.fmi import Plant, fmu_path
from scara_cosim.sim import FmuController, Master, simulate
from scara_cosim.study import EXPERIMENTS, PAPER_CONTROLLERS, run_experiment, search_all
from scara_cosim.study.experiments import ALL_CONTROLLERS
from scara_cosim.study.robustness import FP_SEARCH_TOL

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from support.controller_fmus import build_controller_fmu  # noqa: E402  (the tests' C PD FMU)
from support.fmi_harness import bench_harness  # noqa: E402  (the C importer of the FMU tests)

__all__ = ["harness_us_per_step", "master_us_per_step", "per_step_table", "controller_fmus",
           "main"]


def harness_us_per_step(path: str, n_steps: int, torques=None) -> float:
    """µs of one setReal + doStep timed in C by the second importer (tests/support/fmi_harness.c):
    the floor. With ``torques``, along that run from its start (q = 0), else the harness's
    own accuracy case."""
    q0 = (0.3, -0.5) if torques is None else (0.0, 0.0)
    return bench_harness(path, n_steps, q0=q0, torques=torques) / 1e3


def master_us_per_step(name, plant: Plant, t_end: float, loop: str) -> float:
    """µs per step of the master's loop ``loop`` (reference precomputed, as in a run);
    ``name`` is a registry name or a controller object (a controller FMU)."""
    controller = make_controller(name) if isinstance(name, str) else name
    master = Master(controller, t_end, plant=plant, stepper=loop)
    try:
        master.start()
        t0 = time.perf_counter()
        master.run_until()
        elapsed = time.perf_counter() - t0
        n = len(master.result().log) - 1
    finally:
        master.free()
    return elapsed / n * 1e6


def controller_fmus(folder: Path) -> dict[str, FmuController]:
    """The PD as controller FMUs: built from C (tests/support/controller_fmu/) and exported
    by ``scara-cosim export controller pd`` (pythonfmu)."""
    from scara_cosim.app import controller_spec, export_controller

    return {"pd as a C controller FMU": FmuController(build_controller_fmu(folder)),
            "pd exported (pythonfmu)": FmuController(
                export_controller(controller_spec("pd"), folder / "pd_exported.fmu"))}


def per_step_table(path: str, t_end: float, rounds: int,
                   fmus: dict[str, FmuController]) -> dict[str, list[float]]:
    """Rounds of the floor, then every law compiled and in Python, then the controller
    FMUs, interleaved."""
    plant = Plant(path)
    times: dict[str, list[float]] = {}
    n = int(round(t_end / 1e-3))
    torques = {}
    for name in ALL_CONTROLLERS:  # load numba and every compiled law before timing
        res = simulate(make_controller(name), t_end, plant=plant, stepper="compiled")
        torques[name] = np.ascontiguousarray(res.log.torque[:-1])
    for fmu in fmus.values():  # and the controller-FMU loop
        simulate(fmu, 1.0, plant=plant, stepper="compiled")
    for _ in range(rounds):
        times.setdefault("floor", []).append(harness_us_per_step(path, n))
        for name in ALL_CONTROLLERS:
            times.setdefault(f"{name} harness", []).append(
                harness_us_per_step(path, n, torques[name]))
            for loop in ("compiled", "python"):
                times.setdefault(f"{name} {loop}", []).append(
                    master_us_per_step(name, plant, t_end, loop))
        for label, fmu in fmus.items():
            for loop in ("compiled", "python"):
                times.setdefault(f"{label} {loop}", []).append(
                    master_us_per_step(fmu, plant, t_end, loop))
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
    with tempfile.TemporaryDirectory() as folder:
        times = per_step_table(path, args.t_end, args.rounds, controller_fmus(Path(folder)))
    floor = min(times["floor"])
    print(f"per-step cost over {args.t_end:g} s runs ({int(args.t_end / 1e-3)} steps of 1 ms), "
          f"{args.rounds} interleaved rounds, min / median in µs:")
    print(f"  setReal + doStep in C (harness, its accuracy case): {floor:5.2f} / "
          f"{statistics.median(times['floor']):5.2f}")
    print("  per law: the harness holding that law's torques along its run (its floor), then "
          "the loops; x: over that floor")
    for name in ALL_CONTROLLERS:
        own = min(times[f"{name} harness"])
        cells = []
        for loop in ("harness", "compiled", "python"):
            t = times[f"{name} {loop}"]
            cells.append(f"{loop} {min(t):5.2f} / {statistics.median(t):5.2f} "
                         f"({min(t) / own:4.2f} x)")
        print(f"  {name:14s} " + "   ".join(cells))
    own = min(times["pd harness"])
    print("  the pd as a controller FMU beside the plant, x: over the pd harness")
    for label in ("pd as a C controller FMU", "pd exported (pythonfmu)"):
        cells = []
        for loop in ("compiled", "python"):
            t = times[f"{label} {loop}"]
            cells.append(f"{loop} {min(t):6.2f} / {statistics.median(t):6.2f} "
                         f"({min(t) / own:5.2f} x)")
        print(f"  {label:26s} " + "   ".join(cells))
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
