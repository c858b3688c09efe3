"""A controller FMU that aborts its host, in sweeps of 2 workers beside PD, N times: how many ended, how many lost exactly its rows.

Each try is ``scara-cosim sweep run`` as a subprocess, under a timeout (a hang counts
as not ended; its process group is killed). A try "lost exactly the crashing rows"
when it exited 0, every row of the crashing FMU is ``error`` with the reason that its
worker process died, and every PD row equals, value for value (all but run_id, which
hashes the spec, and wall_time), the row of a sweep without the crashing FMU::

    python benchmarks/bench_sweep_crash.py                    # 20 tries, 7 samples, default chunks
    python benchmarks/bench_sweep_crash.py --samples 4 --chunk-size 3
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

__all__ = ["SPEC", "crash_fmu", "sweep", "same_rows", "one_try", "main"]

SPEC = """
name = "crash beside pd"
controllers = [{controllers}]
samples = {samples}
seed = 1
t_end = 2.0
[uncertain.fc1]
distribution = "uniform"
low = 0.8
high = 1.2
"""
DIED = "the worker process running it died"


def crash_fmu(folder: Path) -> Path:
    """The test controller FMU that calls abort() (tests/support/controller_fmu, PD_CRASH)."""
    sys.path.insert(0, str(ROOT / "tests"))
    from support.controller_fmus import build_controller_fmu

    return build_controller_fmu(folder, "crash", 2)


def sweep(spec: Path, out: Path, timeout: float, chunk: int | None) -> tuple[int | None, str, float]:
    """Run ``sweep run`` as a subprocess: (exit code or None after the timeout, stderr, s)."""
    argv = [sys.executable, "-m", "scara_cosim.app.cli", "sweep", "run", str(spec), "--out",
            str(out), "--workers", "2", "--quiet"]
    if chunk:
        argv += ["--chunk-size", str(chunk)]
    start = time.monotonic()
    proc = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    try:
        _, err = proc.communicate(timeout=timeout)
        code = proc.returncode
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)  # its workers with it
        _, err = proc.communicate()
        code = None
    return code, err, time.monotonic() - start


def same_rows(a, b) -> bool:
    """Every stored value equal but run_id and wall_time (NaN equal to NaN)."""
    cols = [c for c in a.columns if c not in ("run_id", "wall_time")]
    if len(a) != len(b) or list(a.columns) != list(b.columns):
        return False
    a, b = a[cols].reset_index(drop=True), b[cols].reset_index(drop=True)
    for col in cols:
        x, y = a[col].to_numpy(), b[col].to_numpy()
        if x.dtype.kind == "f":
            if not np.array_equal(x, y, equal_nan=True):
                return False
        elif list(x) != list(y):
            return False
    return True


def one_try(spec: Path, out: Path, reference, fmu: str, timeout: float,
            chunk: int | None) -> tuple[bool, bool, str]:
    """(ended, exactly the crashing rows lost, one line on what happened)."""
    from scara_cosim.sweep import read_runs

    code, err, seconds = sweep(spec, out, timeout, chunk)
    if code is None:
        return False, False, f"hung: killed after {timeout:g} s"
    if code != 0:
        lines = err.strip().splitlines()
        return True, False, f"exit {code} in {seconds:.1f} s: {lines[-1] if lines else ''}"
    table = read_runs(out)
    crashed = table[table.controller == fmu]
    pd_rows = table[table.controller == "pd"]
    crash_lost = (len(crashed) == len(reference) and set(crashed.status) == {"error"}
                  and all(DIED in r for r in crashed.reason))
    exact = crash_lost and same_rows(pd_rows, reference)
    return True, exact, f"exit 0 in {seconds:.1f} s, pd rows equal: {same_rows(pd_rows, reference)}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tries", type=int, default=20)
    parser.add_argument("--samples", type=int, default=7)
    parser.add_argument("--chunk-size", type=int, default=None)
    parser.add_argument("--timeout", type=float, default=300.0, help="s per try")
    args = parser.parse_args(argv)
    from scara_cosim.sweep import read_runs

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        fmu = str(crash_fmu(tmp))
        alone, both = tmp / "alone.toml", tmp / "both.toml"
        alone.write_text(SPEC.format(controllers='"pd"', samples=args.samples))
        both.write_text(SPEC.format(controllers=f'"pd", "{fmu}"', samples=args.samples))
        code, err, _ = sweep(alone, tmp / "alone", args.timeout, args.chunk_size)
        if code != 0:
            print(f"the sweep without the crashing FMU failed ({code}): {err.strip()}")
            return 1
        reference = read_runs(tmp / "alone")
        ended = exact = 0
        for i in range(args.tries):
            done, right, line = one_try(both, tmp / f"try{i}", reference, fmu, args.timeout,
                                        args.chunk_size)
            ended, exact = ended + done, exact + right
            print(f"try {i + 1}: {line}", flush=True)
    print(f"{ended} of {args.tries} ended, {exact} with exactly the crashing rows lost "
          f"({args.samples} samples, chunk size {args.chunk_size or 'default'})")
    return 0 if exact == args.tries else 1


if __name__ == "__main__":
    sys.exit(main())
