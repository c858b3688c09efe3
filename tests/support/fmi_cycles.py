"""Builds and runs tests/support/fmi_cycles.c, the instance-lifecycle loop for valgrind and LeakSanitizer."""

from __future__ import annotations

import functools
import shutil
import subprocess
import tempfile
from pathlib import Path

from fmpy import read_model_description

__all__ = ["CyclesError", "compile_cycles", "cycles_command"]

SOURCE = Path(__file__).with_name("fmi_cycles.c")
CFLAGS = ("-O1", "-g", "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror")


class CyclesError(RuntimeError):
    """The loop could not be built."""


@functools.lru_cache(maxsize=None)
def _compile_cached(source: str, mtime_ns: int) -> Path:
    # keyed on the source's mtime, so an edit during a session recompiles
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise CyclesError("no C compiler (cc) on PATH")
    exe = Path(tempfile.mkdtemp(prefix="fmi_cycles_")) / "cycles"
    proc = subprocess.run([cc, *CFLAGS, "-o", str(exe), source, "-ldl", "-lm"],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise CyclesError(f"compiling {source} failed:\n{proc.stderr}")
    return exe


def compile_cycles() -> Path:
    """Compile tests/support/fmi_cycles.c once per session and return the executable."""
    return _compile_cached(str(SOURCE), SOURCE.stat().st_mtime_ns)


def cycles_command(fmu_dir, n: int) -> list[str]:
    """The command that runs ``n`` cycles on the extracted FMU in ``fmu_dir``."""
    fmu_dir = Path(fmu_dir)
    md = read_model_description(str(fmu_dir))
    so = fmu_dir / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    return [str(compile_cycles()), str(so), (fmu_dir / "resources").as_uri(), md.guid, str(n)]
