"""Benchmark: the FMU's robustness checks at full size: a long fuzz run (plain and ASan+UBSan), valgrind, libcosim.

Prints the figures the test suite checks at CI size: fuzz sequences, calls and wall time,
the sanitizers' verdict, valgrind's verdict and time over instance cycles, and the
largest difference between libcosim and fmpy on the accuracy case.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from support import fmi_cycles  # noqa: E402  (the checks live with the tests)
from fmi_fuzz import run as fmi_fuzz_run  # noqa: E402
from support import sanitized_fmu  # noqa: E402
from fmpy import extract  # noqa: E402

from scara_cosim.fmi import fmu_path  # noqa: E402


def _fuzz(label, folder, n, first, env, call_limit):
    report = fmi_fuzz_run.run_fuzz(folder, n, first, workers=2, call_limit=call_limit,
                                   hang_limit=max(10.0, 10 * call_limit), env=env,
                                   max_failures=10)
    calls = report.stats.get("calls", 0)
    print(f"  {label:28s} {report.sequences:7d} sequences {calls:9d} calls "
          f"{report.elapsed:7.1f} s  {len(report.failures)} failed")
    if report.failures:
        print("    " + report.describe(2).replace("\n", "\n    "))


def _valgrind(folder, cycles):
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        print("  valgrind: not installed")
        return
    cmd = [valgrind, "--error-exitcode=99", "--leak-check=full",
           "--errors-for-leak-kinds=definite,indirect", "-q",
           *fmi_cycles.cycles_command(folder, cycles)]
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    verdict = "clean" if proc.returncode == 0 else f"exit {proc.returncode}: {proc.stderr[-500:]}"
    print(f"  valgrind, {cycles} instance cycles: {time.perf_counter() - start:.1f} s, {verdict}")


def _libcosim():
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-s", "-p", "no:cacheprovider",
                           str(Path(__file__).resolve().parent.parent / "tests" /
                               "test_fmu_libcosim.py")], capture_output=True, text=True)
    line = next((s for s in proc.stdout.splitlines() if "libcosim vs fmpy" in s), "not run")
    print(f"  {line.strip()} ({'passed' if proc.returncode == 0 else 'FAILED'})")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sequences", type=int, default=20_000, help="plain fuzz sequences")
    parser.add_argument("--sanitized-sequences", type=int, default=2_000)
    parser.add_argument("--first-seed", type=int, default=100_000)
    parser.add_argument("--cycles", type=int, default=1000, help="valgrind instance cycles")
    args, _ = parser.parse_known_args(argv)   # ./dev.sh bench passes every bench the same
    folder = extract(str(fmu_path()))
    print("FMU robustness checks")
    _fuzz("fuzz", folder, args.sequences, args.first_seed, None, 1.0)
    try:
        sanitized = extract(str(sanitized_fmu.build_sanitized_fmu()))
        _fuzz("fuzz under ASan+UBSan", sanitized, args.sanitized_sequences, args.first_seed,
              sanitized_fmu.environment(), 5.0)
    except sanitized_fmu.SanitizerUnavailable as err:
        print(f"  sanitizers: unavailable ({err})")
    _valgrind(folder, args.cycles)
    _libcosim()
    return 0


if __name__ == "__main__":
    sys.exit(main())
