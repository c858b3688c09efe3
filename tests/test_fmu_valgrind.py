"""valgrind over the FMU's instance cycles (no error, no leak) and over the compiled loop with controller FMUs of each kind (no error in an FMU)."""

import os
import shutil
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from support import fmi_cycles
from support.controller_fmus import exported_controller_fmu

CYCLES = 1000
VALGRIND = ("--error-exitcode=99", "--leak-check=full", "--errors-for-leak-kinds=definite,indirect",
            "--show-leak-kinds=definite,indirect", "--track-origins=yes", "-q")
ROOT = Path(__file__).resolve().parents[1]
RUNS = Path(__file__).with_name("support") / "compiled_controller_runs.py"
# For the interpreter: addressability only (invalid reads, writes and frees, what corrupts
# a heap). CPython is not clean under memcheck's definedness checks, and without them the
# run takes half the time; leaks are the interpreter's, which frees little at exit.
PYTHON_VALGRIND = ("-q", "--leak-check=no", "--undef-value-errors=no", "--num-callers=12")
# Where valgrind's reports outside the FMUs sit (ld.so's strncmp reads 8 bytes at a
# time); an error is the FMUs' when its first frame outside these is in one.
_RUNTIME = ("vgpreload_", "/libc.so", "/ld-linux", "libstdc++", "libgcc_s")
# Kinds that are never the interpreter's noise, wherever they are.
_ALWAYS = {"InvalidWrite", "InvalidFree", "MismatchedFree", "InvalidJump"}


def _valgrind() -> str:
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.skip("valgrind is not installed (./dev.sh installs it from Debian when it runs "
                    "as root with apt-get)")
    return valgrind


def test_instance_cycles_are_clean_under_valgrind(fmu_files):
    cmd = [_valgrind(), *VALGRIND, *fmi_cycles.cycles_command(fmu_files.unzipdir, CYCLES)]
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    print(f"valgrind, {CYCLES} cycles: {time.perf_counter() - start:.1f} s")
    assert proc.returncode == 0, f"valgrind exit {proc.returncode}:\n{proc.stderr[-6000:]}"
    assert proc.stdout.strip() == f"cycles {CYCLES} ok"
    assert "==" not in proc.stderr, proc.stderr[-6000:]   # -q: valgrind says nothing when clean


def fmu_errors(report: Path) -> list[str]:
    """The errors of a valgrind XML report that are an FMU's (its library, under an
    extracted ``binaries/`` folder, is where it happened) or never the interpreter's."""
    found = []
    for error in ET.parse(report).getroot().iter("error"):
        kind = error.findtext("kind")
        if kind.startswith("Leak_"):
            continue
        frames = [(f.findtext("obj") or "", f.findtext("fn") or "?")
                  for f in error.find("stack").iter("frame")]
        own = next((f for f in frames if not any(r in f[0] for r in _RUNTIME)), ("", "?"))
        if kind in _ALWAYS or "/binaries/" in own[0]:
            what = error.findtext("what") or error.findtext("xwhat/text")
            found.append(f"{kind}: {what} in " + " < ".join(fn for _, fn in frames[:6]))
    return found


@pytest.mark.slow
def test_the_compiled_loop_with_controller_fmus_is_clean_under_valgrind(controller_fmus,
                                                                        tmp_path):
    valgrind = _valgrind()
    fmus = [str(controller_fmus("feedthrough", 2)), str(controller_fmus("feedthrough", 3)),
            str(exported_controller_fmu(tmp_path, "pd"))]
    command = [sys.executable, str(RUNS), "0.05", *fmus]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONMALLOC": "malloc"}
    # natively first: the same runs, and numba's cache filled (compiling under valgrind
    # would take minutes)
    native = subprocess.run(command, capture_output=True, text=True, env=env, timeout=300)
    expected = "".join(f"{fmu} ok compiled\n" for fmu in fmus)
    assert (native.returncode, native.stdout, native.stderr) == (0, expected, "")
    report = tmp_path / "valgrind.xml"
    start = time.perf_counter()
    proc = subprocess.run([valgrind, *PYTHON_VALGRIND, "--xml=yes", f"--xml-file={report}",
                           *command],
                          capture_output=True, text=True, env=env, timeout=900)
    print(f"valgrind, compiled loop with {len(fmus)} controller FMUs: "
          f"{time.perf_counter() - start:.1f} s")
    assert (proc.returncode, proc.stdout) == (0, expected), proc.stderr[-3000:]
    errors = fmu_errors(report)
    assert not errors, "\n".join(errors)
