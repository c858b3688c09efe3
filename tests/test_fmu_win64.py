"""The Windows DLLs of both FMUs: FMI exports only, system imports only, Linux's numbers in Wine."""

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from support import fmi_harness
from support import pe_image
from references import reference_plant as rp
from support import wine_runner
from support.fmi_functions import FMI2_FUNCTIONS, FMI3_FUNCTIONS

MINGW_CC = "x86_64-w64-mingw32-gcc"
MINGW_OBJDUMP = "x86_64-w64-mingw32-objdump"
WIN64_DLL = {2: "binaries/win64/ScaraSR800.dll", 3: "binaries/x86_64-windows/ScaraSR800.dll"}
FUNCTIONS = {2: FMI2_FUNCTIONS, 3: FMI3_FUNCTIONS}
# Windows' own DLLs (kernel, C runtime): anything else, a MinGW runtime DLL above all, would
# have to be shipped next to the FMU's DLL.
SYSTEM_DLL = re.compile(r"(kernel32|msvcrt|ucrtbase|api-ms-win-crt-[a-z-]+-l1-1-0)\.dll",
                        re.IGNORECASE)
WINE_TOL = 1e-12  # Windows under Wine vs Linux, same harness, rad and rad/s; measured 0
# (bit-identical); 3.5e-18 with friction_eps > 0, the one case calling tanh (MinGW's, not glibc's)


@pytest.fixture(scope="module")
def win64_dll(any_fmu_files):
    """Return the DLL of the extracted FMU; skip when no cross compiler could have built it."""
    folder = WIN64_DLL[any_fmu_files.version]
    dll = Path(any_fmu_files.unzipdir) / folder
    if not dll.exists():
        if shutil.which(MINGW_CC) is None:
            pytest.skip(f"no {MINGW_CC} (Debian: gcc-mingw-w64-x86-64), so the FMU has no "
                        f"{folder}; ./dev.sh installs it when run as root")
        pytest.fail(f"{MINGW_CC} is installed but the FMU has no {folder}: "
                    "rebuild it with ./dev.sh build-fmu")
    return dll


@pytest.fixture(scope="module")
def wine_prefix():
    """Return the project's Wine prefix, created on first use; skip when Wine is missing."""
    if wine_runner.wine_loader() is None:
        pytest.skip("no Wine (Debian: wine64); ./dev.sh installs it when run as root")
    prefix, _ = wine_runner.prepare_prefix()
    return prefix


def test_dll_exports_exactly_the_fmi_functions(win64_dll, any_fmu_files):
    expected = FUNCTIONS[any_fmu_files.version]
    image = pe_image.read_pe(win64_dll)
    assert image.machine == pe_image.MACHINE_AMD64 and image.is_dll
    assert set(image.exports) == expected, sorted(set(image.exports) ^ expected)
    assert len(image.exports) == len(expected) and image.unnamed_exports == 0


def test_dll_imports_only_windows_system_dlls(win64_dll):
    imports = pe_image.read_pe(win64_dll).imports
    assert imports, "no import table"
    assert all(SYSTEM_DLL.fullmatch(name) for name in imports), imports


@pytest.mark.skipif(shutil.which(MINGW_OBJDUMP) is None, reason=f"no {MINGW_OBJDUMP}")
def test_pe_reader_agrees_with_objdump(win64_dll):
    text = subprocess.run([MINGW_OBJDUMP, "-p", str(win64_dll)], capture_output=True,
                          text=True, check=True).stdout
    exports = re.findall(r"^\s*\[\s*\d+\] (\w+)$", text, re.MULTILINE)
    dlls = re.findall(r"^\s*DLL Name: (\S+)$", text, re.MULTILINE)
    image = pe_image.read_pe(win64_dll)
    assert exports == list(image.exports)
    assert dlls == list(image.imports)


def test_pe_reader_refuses_a_non_pe_file(tmp_path):
    bogus = tmp_path / "bogus.dll"
    bogus.write_bytes(b"MZ" + bytes(200))
    with pytest.raises(pe_image.PeFormatError, match="no PE signature"):
        pe_image.read_pe(bogus)


CASES = {
    "accuracy case": {},
    "FP switch": {"FP": 2.0, "t_perturb": 0.7},
    "smooth friction (tanh)": {"friction_eps": 0.01},
}


@pytest.mark.parametrize("start_values", CASES.values(), ids=CASES.keys())
def test_win64_under_wine_equals_linux64(win64_dll, wine_prefix, any_fmu_path, start_values):
    case = rp.ACCURACY_CASE
    args = (any_fmu_path, case["t_end"], case["dt"], case["q0"], start_values)
    linux = fmi_harness.run_harness(*args, platform="linux64")
    windows = fmi_harness.run_harness(*args, platform="win64")
    np.testing.assert_array_equal(windows[:, 0], linux[:, 0])
    np.testing.assert_allclose(windows[:, 1:], linux[:, 1:], rtol=0, atol=WINE_TOL)
    assert np.ptp(linux[:, 1]) > 1e-2  # the arm moves: equal results are not two idle arms
