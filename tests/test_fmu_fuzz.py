"""Random FMI call sequences on the FMU's C API, in child processes, hold the FMI 2.0 rules.

The fuzzer and its oracle are in tests/fmi_fuzz/. The run is seeded: every failure names
its seed, and ``python tests/fmi_fuzz/run.py --seed N -v`` replays it call by call. CI runs
:data:`CI_SEQUENCES` sequences; set ``SCARA_COSIM_FUZZ_SEQUENCES`` (and
``SCARA_COSIM_FUZZ_SEED``, the first seed) for a longer run, or use
``benchmarks/bench_fmu_fuzz.py``.
"""

import os
import sys
import threading

import pytest

from fmi_fuzz import run as fmi_fuzz_run

CI_SEQUENCES = 5000
CALL_LIMIT = 1.0     # s: no FMI call may take longer (bounded work per call)
HANG_LIMIT = 10.0    # s without progress: the child is killed as hung


def _settings():
    n = int(os.environ.get("SCARA_COSIM_FUZZ_SEQUENCES", CI_SEQUENCES))
    first = int(os.environ.get("SCARA_COSIM_FUZZ_SEED", 0))
    return n, first


# What the run must have exercised for its invariants to mean something.
EXERCISED = ("fmi2DoStep:OK", "fmi2DoStep:Discard", "fmi2NewDiscreteStates:OK",
             "fmi2SetFMUstate:OK", "fmi2DeSerializeFMUstate:OK", "fmi2GetEventIndicators:OK",
             "refused:damaged state", "refused:foreign state", "entered:Error",
             "left:Error")


def test_fuzzed_call_sequences_keep_the_fmi_rules(fmu_files):
    n, first = _settings()
    report = fmi_fuzz_run.run_fuzz(fmu_files.unzipdir, n, first, workers=2,
                                   call_limit=CALL_LIMIT, hang_limit=HANG_LIMIT,
                                   max_failures=5)
    print(f"fuzz: {report.sequences} sequences, {report.stats.get('calls', 0)} calls, "
          f"{report.elapsed:.1f} s")
    assert not report.failures, report.describe()
    assert report.sequences == n
    missing = [key for key in EXERCISED if not report.stats.get(key)]
    assert not missing, f"the run never reached {missing}: {sorted(report.stats)}"


def _watch(code, tmp_path):
    report, lock = fmi_fuzz_run.FuzzReport(), threading.Lock()
    trace = tmp_path / "trace"
    trace.write_text("#0 fmi2DoStep(t=0.0, h=1e9)\n")
    nxt = fmi_fuzz_run._watch([sys.executable, "-c", code], None, 2.0, str(trace), report, lock)
    return nxt, report


@pytest.mark.parametrize("code,fragment", [
    ("import time; print('{\"start\": 7}', flush=True); time.sleep(30)", "no answer within 2.0 s"),
    ("import os, signal; print('{\"start\": 7}', flush=True); os.kill(os.getpid(), signal.SIGSEGV)",
     "signal SIGSEGV"),
    ("import os; print('{\"start\": 7}', flush=True); os._exit(87)",
     "UndefinedBehaviorSanitizer"),
], ids=["hang", "signal", "sanitizer-exit"])
def test_watchdog_reports_hangs_crashes_and_sanitizer_exits(tmp_path, code, fragment):
    nxt, report = _watch(code, tmp_path)
    assert nxt == 8                      # the other seeds go on in a fresh child
    assert [f["seed"] for f in report.failures] == [7]
    assert fragment in report.failures[0]["message"]
    assert report.failures[0]["trace"][0] == "#0 fmi2DoStep(t=0.0, h=1e9)"
