"""Benchmark of a tuning study: its wall time on 2 workers against 1, interleaved, and whether both give the same trials.

    python benchmarks/bench_tune.py [SPEC] [--repeats 3] [--budget N] [--keep DIR]

Each repeat runs ``scara-cosim tune SPEC`` once with ``--workers 2`` and once with
``--workers 1``, alternately, each in a fresh process and folder, so a drift in the
machine's speed falls on both. It prints min and median per worker count, and compares
every run's trials with the first run's.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["one_study", "main"]


def one_study(spec: str, out: Path, workers: int, budget: int | None) -> tuple[float, dict]:
    """(wall seconds, tune.json's content) of one ``tune`` command in a process of its own."""
    command = [sys.executable, "-m", "scara_cosim.app.cli", "tune", spec, "--out", str(out),
               "--workers", str(workers), "--quiet"]
    if budget is not None:
        command += ["--budget", str(budget)]
    start = time.perf_counter()
    subprocess.run(command, check=True)
    wall = time.perf_counter() - start
    return wall, json.loads((out / "tune.json").read_text(encoding="utf-8"))


def _trials(data: dict) -> dict:
    return {key: found["trials"] for key, found in data["controllers"].items()}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("spec", nargs="?", default="fair_comparison")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--budget", type=int, default=None)
    parser.add_argument("--keep", type=Path, default=None,
                        help="keep the study folders here (default: a temporary folder)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as scratch:
        root = args.keep or Path(scratch)
        walls: dict[int, list[float]] = {2: [], 1: []}
        first = None
        for repeat in range(args.repeats):
            for workers in (2, 1):
                wall, data = one_study(args.spec, root / f"w{workers}-{repeat}", workers,
                                       args.budget)
                walls[workers].append(wall)
                first = first or _trials(data)
                same = _trials(data) == first
                print(f"repeat {repeat}, {workers} worker(s): {wall:.1f} s; trials "
                      f"{'the same as the first run' if same else 'DIFFER from the first run'}",
                      flush=True)
    for workers, found in walls.items():
        print(f"{workers} worker(s): min {min(found):.1f} s, median "
              f"{statistics.median(found):.1f} s (runs {', '.join(f'{w:.1f}' for w in found)})")
    print(f"speed-up of the medians: "
          f"{statistics.median(walls[1]) / statistics.median(walls[2]):.2f}")


if __name__ == "__main__":
    main()
