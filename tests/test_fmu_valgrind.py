"""valgrind over 1000 instantiate / initialise / step / state / serialize / free cycles: no error, no leak."""

import shutil
import subprocess
import time

import pytest

from support import fmi_cycles

CYCLES = 1000
VALGRIND = ("--error-exitcode=99", "--leak-check=full", "--errors-for-leak-kinds=definite,indirect",
            "--show-leak-kinds=definite,indirect", "--track-origins=yes", "-q")


def test_instance_cycles_are_clean_under_valgrind(fmu_files):
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.skip("valgrind is not installed (./dev.sh installs it from Debian when it runs "
                    "as root with apt-get)")
    cmd = [valgrind, *VALGRIND, *fmi_cycles.cycles_command(fmu_files.unzipdir, CYCLES)]
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    print(f"valgrind, {CYCLES} cycles: {time.perf_counter() - start:.1f} s")
    assert proc.returncode == 0, f"valgrind exit {proc.returncode}:\n{proc.stderr[-6000:]}"
    assert proc.stdout.strip() == f"cycles {CYCLES} ok"
    assert "==" not in proc.stderr, proc.stderr[-6000:]   # -q: valgrind says nothing when clean
