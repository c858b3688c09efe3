"""Builds the FMU with AddressSanitizer and UndefinedBehaviorSanitizer in build/sanitize/, and their run environment.

The build is the normal CMake build of ``fmu_src/`` in its own folder with extra
compiler flags, so the normal FMU is not touched. ``-fsanitize=undefined`` leaves out
``float-cast-overflow`` (a double too large for the integer it is converted to) and
``float-divide-by-zero``, so both are added; ``-fno-sanitize-recover=all`` makes every
report fatal. A report exits with its own code (:data:`EXIT_CODES`), not the 1 of an
ordinary failure. Python processes and executables not built with ASan need the ASan
runtime loaded first, which :func:`environment` does with ``LD_PRELOAD``.
"""

from __future__ import annotations

import functools
import os
import shutil
import subprocess
import sys
from pathlib import Path

__all__ = ["SANITIZE_FLAGS", "ASAN_EXIT", "UBSAN_EXIT", "EXIT_CODES", "SanitizerUnavailable",
           "build_sanitized_fmu", "runtime_library", "environment"]

ROOT = Path(__file__).resolve().parents[2]
BUILD_DIR = ROOT / "build" / "sanitize"
SANITIZE_FLAGS = ("-fsanitize=address,undefined,float-cast-overflow,float-divide-by-zero "
                  "-fno-sanitize-recover=all -fno-omit-frame-pointer -g -O1")
ASAN_EXIT, UBSAN_EXIT = 86, 87
EXIT_CODES = {ASAN_EXIT: "AddressSanitizer", UBSAN_EXIT: "UndefinedBehaviorSanitizer"}


class SanitizerUnavailable(RuntimeError):
    """The compiler or CMake cannot build with the sanitizers here."""


def _cmake() -> str:
    local = Path(sys.executable).parent / "cmake"
    found = str(local) if local.exists() else shutil.which("cmake")
    if found is None:
        raise SanitizerUnavailable("no cmake")
    return found


def _compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise SanitizerUnavailable("no C compiler")
    return cc


def build_sanitized_fmu(build_dir: Path = BUILD_DIR) -> Path:
    """Configure and build the sanitized FMU; return its ``.fmu`` (rebuilt only when stale).

    Raises
    ------
    SanitizerUnavailable
        If CMake or a compiler is missing, or the build fails (its output in the message).
    """
    cmake = _cmake()
    steps = [[cmake, "-S", str(ROOT / "fmu_src"), "-B", str(build_dir),
              "-DCMAKE_BUILD_TYPE=Debug", f"-DCMAKE_C_COMPILER={_compiler()}",
              f"-DCMAKE_C_FLAGS={SANITIZE_FLAGS}", "-DSR800_WIN64=OFF",
              f"-DPython3_EXECUTABLE={sys.executable}"],
             [cmake, "--build", str(build_dir), "--parallel", "2"]]
    for cmd in steps:
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise SanitizerUnavailable(f"'{' '.join(cmd)}' failed:\n{proc.stdout}\n{proc.stderr}")
    fmu = build_dir / "ScaraSR800.fmu"
    if not fmu.exists():
        raise SanitizerUnavailable(f"the sanitized build wrote no {fmu}")
    return fmu


@functools.lru_cache(maxsize=1)
def runtime_library() -> str:
    """Path of the compiler's ASan runtime (libasan.so), for ``LD_PRELOAD``."""
    proc = subprocess.run([_compiler(), "-print-file-name=libasan.so"], capture_output=True,
                          text=True)
    path = proc.stdout.strip()
    if proc.returncode != 0 or not os.path.isabs(path) or not os.path.exists(path):
        raise SanitizerUnavailable(f"the compiler knows no libasan.so ({path!r})")
    return os.path.realpath(path)


def environment(base=None, detect_leaks: bool = False, preload: bool = True) -> dict:
    """Environment for a process that loads the sanitized FMU.

    Parameters
    ----------
    base : mapping, optional
        Starting environment (default ``os.environ``).
    detect_leaks : bool
        Run LeakSanitizer at exit: right for a C harness, wrong for Python, whose own
        allocations at exit are not freed.
    preload : bool
        Put the ASan runtime in ``LD_PRELOAD`` (for Python and non-ASan executables).
    """
    env = dict(os.environ if base is None else base)
    env["ASAN_OPTIONS"] = (f"exitcode={ASAN_EXIT}:halt_on_error=1:abort_on_error=0:"
                           f"detect_leaks={int(detect_leaks)}:allocator_may_return_null=1")
    env["UBSAN_OPTIONS"] = f"exitcode={UBSAN_EXIT}:halt_on_error=1:print_stacktrace=1"
    if preload:
        env["LD_PRELOAD"] = runtime_library()
    return env
