"""Runs the FMU through the independent C importer tests/support/fmi_harness.c instead of fmpy."""

from __future__ import annotations

import dataclasses
import functools
import shutil
import subprocess
import tempfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description

from support import wine_runner

__all__ = ["HarnessError", "PLATFORMS", "compile_harness", "run_harness", "bench_harness"]

MODEL_IDENTIFIER = "ScaraSR800"
SOURCE = Path(__file__).with_name("fmi_harness.c")
CFLAGS = ("-O2", "-std=c99", "-Wall", "-Wextra", "-Werror")
_OUTPUTS = ("q1", "q2", "qd1", "qd2")


@dataclasses.dataclass(frozen=True)
class _Platform:
    compilers: tuple[str, ...]
    flags: tuple[str, ...]
    exe: str
    binaries: Mapping[str, str]  # the FMU's binary by FMI version, relative to the FMU


PLATFORMS = {
    "linux64": _Platform(("cc", "gcc"), ("-ldl", "-lm"), "harness",
                         {"2.0": f"binaries/linux64/{MODEL_IDENTIFIER}.so",
                          "3.0": f"binaries/x86_64-linux/{MODEL_IDENTIFIER}.so"}),
    # run under Wine; MinGW's C99 strtod/printf so the numbers cross the text boundary exactly
    "win64": _Platform(("x86_64-w64-mingw32-gcc",), ("-D__USE_MINGW_ANSI_STDIO=1",
                                                      "-static-libgcc"), "harness.exe",
                       {"2.0": f"binaries/win64/{MODEL_IDENTIFIER}.dll",
                        "3.0": f"binaries/x86_64-windows/{MODEL_IDENTIFIER}.dll"}),
}
"""How the harness is built and which FMU binary it loads, per platform and FMI version."""


class HarnessError(RuntimeError):
    """The harness could not be built or the FMU failed under it."""


@functools.lru_cache(maxsize=None)
def _compile_cached(source: str, mtime_ns: int, platform: str) -> Path:
    # Keyed on the source's mtime so an edit during a session recompiles; the directory
    # lives for the whole process, which is the session cache the tests want.
    target = PLATFORMS[platform]
    cc = next((found for c in target.compilers if (found := shutil.which(c))), None)
    if cc is None:
        raise HarnessError(f"no C compiler for {platform} ({' or '.join(target.compilers)})")
    exe = Path(tempfile.mkdtemp(prefix="fmi_harness_")) / target.exe
    proc = subprocess.run([cc, *CFLAGS, "-o", str(exe), source, *target.flags],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise HarnessError(f"compiling {source} for {platform} failed:\n{proc.stderr}")
    return exe


def compile_harness(platform: str = "linux64") -> Path:
    """Compile tests/support/fmi_harness.c once per session and return the executable.

    Parameters
    ----------
    platform : str
        A key of :data:`PLATFORMS`: ``"linux64"`` (the host) or ``"win64"`` (MinGW-w64).

    Returns
    -------
    pathlib.Path
    """
    return _compile_cached(str(SOURCE), SOURCE.stat().st_mtime_ns, platform)


def _command(fmu_dir: Path, t_end: float, dt: float, q0, start_values: Mapping[str, float] | None,
             bench: int | None, platform: str, torques: str | None = None) -> list[str]:
    md = read_model_description(str(fmu_dir))
    if md.coSimulation is None:
        raise HarnessError("the FMU declares no CoSimulation interface")
    if md.coSimulation.modelIdentifier != MODEL_IDENTIFIER:
        raise HarnessError(f"modelIdentifier is {md.coSimulation.modelIdentifier!r}")
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    missing = {"tau1", "tau2", *_OUTPUTS} - set(vrs)
    if missing:
        raise HarnessError(f"modelDescription lacks {sorted(missing)}")
    binaries = PLATFORMS[platform].binaries
    if md.fmiVersion not in binaries:
        raise HarnessError(f"the harness does not drive FMI {md.fmiVersion}")
    binary = fmu_dir / binaries[md.fmiVersion]
    if not binary.exists():
        raise HarnessError(f"the FMU has no {binaries[md.fmiVersion]}")
    resources = fmu_dir / "resources"
    if md.fmiVersion == "2.0":
        resources = resources.as_uri()  # FMI 2.0 takes a URI, FMI 3.0 a path
    elif platform == "win64":
        resources = wine_runner.windows_path(resources) + "\\"
    else:
        resources = f"{resources}/"
    if platform == "win64":
        binary = wine_runner.windows_path(binary)
    cmd = [str(compile_harness(platform)), str(binary), str(resources), md.guid,
           *(str(vrs[n]) for n in ("tau1", "tau2", *_OUTPUTS)),
           repr(float(q0[0])), repr(float(q0[1])), repr(float(t_end)), repr(float(dt))]
    if md.fmiVersion == "3.0":
        cmd.append("--fmi3")
    for name, value in (start_values or {}).items():
        if name not in vrs:
            raise HarnessError(f"no variable {name!r} in the FMU")
        cmd += ["--set", str(vrs[name]), repr(float(value))]
    if bench is not None:
        cmd += ["--bench", str(int(bench))]
    if torques is not None:
        cmd += ["--torques", torques]
    return cmd


def _run(fmu_path, t_end, dt, q0, start_values, bench, timeout, platform,
         torques=None) -> str:
    with tempfile.TemporaryDirectory(prefix="fmu_") as tmp:
        fmu_dir = Path(extract(str(fmu_path), unzipdir=tmp))
        table = None
        if torques is not None:
            table = str(Path(tmp) / "torques.txt")
            np.savetxt(table, np.asarray(torques, dtype=float), fmt="%.17g")
        cmd = _command(fmu_dir, t_end, dt, q0, start_values, bench, platform, table)
        if platform == "win64":
            proc = wine_runner.run_windows(cmd[0], cmd[1:], timeout=timeout)
        else:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0:
        raise HarnessError(f"harness exited with {proc.returncode}:\n{proc.stderr[-4000:]}")
    return proc.stdout


def run_harness(fmu_path, t_end: float, dt: float, q0, start_values: Mapping[str, float] | None = None,
                timeout: float = 300.0, platform: str = "linux64", torques=None) -> np.ndarray:
    """Run the accuracy-case torques through the FMU with the C importer.

    Parameters
    ----------
    fmu_path : str or Path
        The ``.fmu`` archive.
    t_end, dt : float
        Length and communication step; ``round(t_end / dt)`` steps are made, at ``k * dt``.
    q0 : sequence of float
        Start values of q1 and q2.
    start_values : mapping, optional
        Further real start values by variable name (parameters such as ``FP``).
    timeout : float
        Seconds before the harness is killed.
    platform : str
        ``"linux64"``: the host harness loads the .so; ``"win64"``: the MinGW-w64 harness
        loads the DLL under Wine (see tests/support/wine_runner.py).
    torques : array of shape (round(t_end / dt), 2), optional
        Torques to hold step by step instead of the accuracy case's.

    Returns
    -------
    ndarray, shape (N, 5)
        Columns time, q1, q2, qd1, qd2 at every communication point, t = 0 included.

    Raises
    ------
    HarnessError
        If the harness cannot be built, the FMU reports an error, or the output is bad.
    """
    out = _run(fmu_path, t_end, dt, q0, start_values, None, timeout, platform, torques)
    lines = out.splitlines()
    if not lines or lines[0] != "time,q1,q2,qd1,qd2":
        raise HarnessError(f"unexpected harness output: {out[:200]!r}")
    data = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    if data.shape != (int(round(t_end / dt)) + 1, 5):
        raise HarnessError(f"harness printed {data.shape} values")
    return data


def bench_harness(fmu_path, n_steps: int, dt: float = 1e-3, q0=(0.3, -0.5),
                  start_values: Mapping[str, float] | None = None,
                  platform: str = "linux64", torques=None) -> float:
    """Return the mean wall time of one fmi2DoStep in ns, timed in C over ``n_steps`` steps.

    Parameters
    ----------
    fmu_path : str or Path
    n_steps : int
    dt : float
        Communication step.
    q0 : sequence of float
    start_values : mapping, optional
    platform : str
        As in :func:`run_harness`.
    torques : array of shape (n, 2), optional
        Torques to hold step by step instead of the accuracy case's (at most n steps).

    Returns
    -------
    float
    """
    out = _run(fmu_path, n_steps * dt, dt, q0, start_values, n_steps, 600.0, platform,
               torques)
    for line in out.splitlines():
        if line.startswith("ns_per_step "):
            return float(line.split()[1])
    raise HarnessError(f"no timing in harness output: {out[:200]!r}")
