"""The stick/slip study at full size: 10,002 runs of scara_cosim/studies/friction_modes.toml, counting the FMU's refusals."""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import pandas as pd

from scara_cosim.fmi import fmu_path
from scara_cosim.sweep import STUDIES_DIR, load_spec, read_runs, run_sweep

__all__ = ["SPEC", "fmu_refusals", "main"]

SPEC = STUDIES_DIR / "friction_modes.toml"


def fmu_refusals(runs: pd.DataFrame) -> pd.DataFrame:
    """The runs that ended because the FMU refused a step for another reason than M losing
    positive definiteness: on ordinary plants there must be none."""
    refused = runs["reason"].str.contains("DoStep failed", regex=False)
    inertia = runs["reason"].str.contains("not positive definite", regex=False)
    return runs[refused & ~inertia]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--fmu", default=None, help="the FMU to run (default: the built one)")
    parser.add_argument("--quick", action="store_true", help="the spec's [quick] size")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    spec = load_spec(SPEC, quick=args.quick)
    fmu = Path(args.fmu) if args.fmu else fmu_path()
    with tempfile.TemporaryDirectory(prefix="bench_friction_") as out:
        start = time.perf_counter()
        run_sweep(spec, out, workers=args.workers, quiet=True, fmu=fmu, outputs=False)
        elapsed = time.perf_counter() - start
        runs = read_runs(out)
    refusals = fmu_refusals(runs)
    print(f"bench_friction_sweep: {len(runs)} runs of {spec.t_end:g} s on {args.workers} "
          f"workers in {elapsed:.1f} s, FMU {fmu}")
    print("  status counts: " + ", ".join(f"{k} {v}" for k, v in
                                          runs["status"].value_counts().items()))
    print(f"  refused steps other than M losing positive definiteness: {len(refusals)}")
    for controller, n in refusals["controller"].value_counts().items():
        print(f"    {controller}: {n}, e.g. {refusals[refusals.controller == controller]['reason'].iloc[0][:200]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
