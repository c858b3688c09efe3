"""The FMU built with ASan + UBSan (build/sanitize/, see tests/support/sanitized_fmu.py) passes the FMU tests and a fuzz run.

Every sanitizer report is fatal and exits with its own code (86 ASan, 87 UBSan), so a
report fails the test with the sanitizer's name and its stack.
"""

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import extract

from support import fmi_cycles
from fmi_fuzz import run as fmi_fuzz_run
from support import sanitized_fmu as san

HERE = Path(__file__).resolve().parent
# The FMU tests that run the binary. Not test_fmu_description (sources and metadata), nor
# test_fmu_limits: its huge, tiny and invalid steps are in the fuzz run below, which is
# far cheaper than its one child process per case under the sanitizers.
FMU_TESTS = ("test_fmu_bad_input.py", "test_fmu_state.py", "test_fmu_jacobian.py",
             "test_fmu_second_importer.py", "test_fmu_accuracy.py",
             "test_fmu_error_state.py", "test_fmu_model_exchange.py")
FUZZ_SEQUENCES = 400
CYCLES = 300


@pytest.fixture(scope="module")
def sanitized(tmp_path_factory):
    """(path of the sanitized .fmu, its extracted folder)."""
    try:
        san.runtime_library()
    except san.SanitizerUnavailable as err:
        pytest.skip(f"the C compiler has no AddressSanitizer runtime: {err}")
    fmu = san.build_sanitized_fmu()
    folder = extract(str(fmu), unzipdir=str(tmp_path_factory.mktemp("sanitized_fmu")))
    return fmu, folder


def _explain(proc) -> str:
    who = san.EXIT_CODES.get(proc.returncode, "no sanitizer")
    return f"exit {proc.returncode} ({who}):\n{proc.stdout[-3000:]}\n{proc.stderr[-6000:]}"


def test_sanitized_binary_has_the_checks(sanitized):
    fmu, _ = sanitized
    with zipfile.ZipFile(fmu) as z:
        so = z.read("binaries/linux64/ScaraSR800.so")
    for symbol in (b"__asan_report_load8", b"__ubsan_handle_float_cast_overflow",
                   b"__ubsan_handle_divrem_overflow"):
        assert symbol in so, symbol


def test_fmu_tests_pass_under_sanitizers(sanitized):
    fmu, _ = sanitized
    env = san.environment()
    env["SCARA_COSIM_FMU"] = str(fmu)
    # "not fmi3": the FMI 3.0 cases of these tests load the normal FMI 3.0 FMU, not this one
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-m", "not slow",
           "-k", "not fmi3", *(str(HERE / name) for name in FMU_TESTS)]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=900,
                          cwd=HERE.parent)
    assert proc.returncode == 0, _explain(proc)
    assert " passed" in proc.stdout.splitlines()[-1]


def test_fuzz_run_under_sanitizers(sanitized):
    _, folder = sanitized
    report = fmi_fuzz_run.run_fuzz(folder, FUZZ_SEQUENCES, first_seed=10_000, workers=2,
                                   call_limit=5.0, hang_limit=30.0, env=san.environment(),
                                   max_failures=3)
    assert not report.failures, report.describe()
    assert report.sequences == FUZZ_SEQUENCES


def test_instance_cycles_leak_nothing_under_asan(sanitized):
    _, folder = sanitized
    proc = subprocess.run(fmi_cycles.cycles_command(folder, CYCLES), capture_output=True,
                          text=True, env=san.environment(detect_leaks=True), timeout=300)
    assert proc.returncode == 0, _explain(proc)
    assert proc.stdout.strip() == f"cycles {CYCLES} ok"


_BUGS = {
    "float-cast-overflow": ("double big = 1e300 * argc; long n = (long)big; return (int)(n & 1);",
                            san.UBSAN_EXIT, "outside the range of representable values"),
    "heap-use-after-free": ("int *p = calloc(4, sizeof *p); free(p); return p[argc];",
                            san.ASAN_EXIT, "heap-use-after-free"),
}


@pytest.mark.parametrize("bug", sorted(_BUGS))
def test_a_report_exits_with_the_sanitizer_code(tmp_path, bug):
    """The exit codes the tests above rely on, checked on known bugs."""
    try:
        san.runtime_library()
    except san.SanitizerUnavailable as err:
        pytest.skip(str(err))
    body, code, text = _BUGS[bug]
    src = tmp_path / "bug.c"
    src.write_text("#include <stdlib.h>\nint main(int argc, char **argv) {\n(void)argv; "
                   f"{body}\n}}\n")
    exe = tmp_path / "bug"
    subprocess.run(["cc", *san.SANITIZE_FLAGS.split(), "-o", str(exe), str(src)], check=True)
    proc = subprocess.run([str(exe)], capture_output=True, text=True,
                          env=san.environment(preload=False))
    assert proc.returncode == code, _explain(proc)
    assert text in proc.stderr
