"""Benchmark: cost of one fmi2DoStep of the SR-800 FMU from Python (fmpy) and from C, side by side."""

from __future__ import annotations

import argparse
import ctypes
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from support import fmi_harness  # noqa: E402  (the C importer lives with the tests)
from support import wine_runner  # noqa: E402
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402

from scara_cosim.fmi import fmu_path  # noqa: E402


def _instance(path):
    md = read_model_description(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    fmu.instantiate()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu.setReal([vr["q1"], vr["q2"]], [0.3, -0.5])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu, vr


def bench_fmpy_wrapper(path, n, dt):
    """fmpy's friendly layer: setReal/doStep/getReal building lists each call."""
    fmu, vr = _instance(path)
    tau_vr = [vr["tau1"], vr["tau2"]]
    out_vr = [vr[n_] for n_ in ("q1", "q2", "qd1", "qd2", "x", "y")]
    start = time.perf_counter()
    for k in range(n):
        t = k * dt
        fmu.setReal(tau_vr, [2.0 * math.sin(1.3 * t), 1.5 * math.cos(0.7 * t) + 0.3])
        fmu.doStep(t, dt)
        fmu.getReal(out_vr)
    elapsed = time.perf_counter() - start
    fmu.terminate()
    fmu.freeInstance()
    return elapsed / n * 1e6


def bench_raw_ctypes(path, n, dt, calls="all"):
    """fmpy's raw ctypes layer with preallocated arrays (what the master does)."""
    fmu, vr = _instance(path)
    tau_vr = (ctypes.c_uint * 2)(vr["tau1"], vr["tau2"])
    out_vr = (ctypes.c_uint * 6)(*[vr[n_] for n_ in ("q1", "q2", "qd1", "qd2", "x", "y")])
    tau = (ctypes.c_double * 2)()
    out = (ctypes.c_double * 6)()
    c = fmu.component
    set_real, do_step, get_real = fmu.fmi2SetReal, fmu.fmi2DoStep, fmu.fmi2GetReal
    start = time.perf_counter()
    for k in range(n):
        t = k * dt
        if calls == "all":
            tau[0] = 2.0 * math.sin(1.3 * t)
            tau[1] = 1.5 * math.cos(0.7 * t) + 0.3
            set_real(c, tau_vr, 2, tau)
        do_step(c, t, dt, 0)
        if calls == "all":
            get_real(c, out_vr, 6, out)
    elapsed = time.perf_counter() - start
    fmu.terminate()
    fmu.freeInstance()
    return elapsed / n * 1e6


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=100_000, help="doSteps per measurement")
    parser.add_argument("--dt", type=float, default=1e-3, help="communication step [s]")
    args = parser.parse_args(argv)
    if args.steps < 1 or not args.dt > 0:
        parser.error(f"--steps must be >= 1 and --dt > 0 (got {args.steps}, {args.dt})")
    path = fmu_path()
    c_us = fmi_harness.bench_harness(path, args.steps, args.dt) / 1000.0
    raw_step = bench_raw_ctypes(path, args.steps, args.dt, calls="doStep")
    raw_all = bench_raw_ctypes(path, args.steps, args.dt)
    wrapper = bench_fmpy_wrapper(path, args.steps, args.dt)
    print(f"FMU doStep cost, {args.steps} steps of {args.dt * 1e3:g} ms "
          f"(h_internal 0.1 ms: {round(args.dt / 1e-4)} RK4 substeps a step)")
    print(f"  {'C harness (dlopen), doStep only':46s} {c_us:8.2f} us/step")
    print(f"  {'Python raw ctypes, doStep only':46s} {raw_step:8.2f} us/step")
    print(f"  {'Python raw ctypes, setReal+doStep+getReal':46s} {raw_all:8.2f} us/step")
    print(f"  {'Python fmpy wrapper, setReal+doStep+getReal':46s} {wrapper:8.2f} us/step")
    try:
        wine_us = fmi_harness.bench_harness(path, args.steps, args.dt, platform="win64") / 1000.0
    except (fmi_harness.HarnessError, wine_runner.WineError) as exc:
        print(f"  win64 DLL under Wine: not run ({str(exc).splitlines()[0]})")
    else:
        print(f"  {'C harness (LoadLibrary), win64 DLL under Wine':46s} {wine_us:8.2f} us/step")
    return 0


if __name__ == "__main__":
    sys.exit(main())
