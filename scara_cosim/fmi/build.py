"""Locate the built ScaraSR800.fmu, building it from fmu_src/ when it is missing or stale.

As a command, ``python -m scara_cosim.fmi.build`` builds build/ScaraSR800.fmu.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

__all__ = ["FmuBuildError", "repository_root", "fmu_path", "build_fmu", "MODEL_IDENTIFIER", "main"]

MODEL_IDENTIFIER = "ScaraSR800"
ENV_FMU = "SCARA_COSIM_FMU"


class FmuBuildError(RuntimeError):
    """The FMU could not be found or built."""


def repository_root() -> Path:
    """Return the checkout this package was installed from (editable install)."""
    return Path(__file__).resolve().parents[2]


def _default_build_dir() -> Path:
    return repository_root() / "build"


def _sources_newer_than(target: Path) -> bool:
    root = repository_root()
    stamp = target.stat().st_mtime
    sources = [root / "scara_cosim" / "plant_variables.toml"]
    sources += [p for p in (root / "fmu_src").rglob("*") if p.is_file()]
    return any(p.stat().st_mtime > stamp for p in sources)


def _cmake() -> str:
    # Prefer the CMake installed into this environment from PyPI, then the system's.
    local = Path(sys.executable).parent / "cmake"
    if local.exists():
        return str(local)
    found = shutil.which("cmake")
    if found is None:
        raise FmuBuildError("cannot build the FMU: no 'cmake' found (pip install cmake)")
    return found


def build_fmu(build_dir: Path | None = None, quiet: bool = False) -> Path:
    """Configure and build the FMU with CMake; return the path of ``ScaraSR800.fmu``.

    Parameters
    ----------
    build_dir : Path, optional
        CMake build folder, default ``<repository>/build``.
    quiet : bool
        Hide CMake's output unless the build fails.

    Raises
    ------
    FmuBuildError
        If ``fmu_src/`` is missing or CMake fails; the message carries CMake's output.
    """
    root = repository_root()
    src = root / "fmu_src"
    if not (src / "CMakeLists.txt").exists():
        raise FmuBuildError(f"cannot build the FMU: {src / 'CMakeLists.txt'} not found")
    build_dir = Path(build_dir or _default_build_dir())
    cmake = _cmake()
    steps = [
        [cmake, "-S", str(src), "-B", str(build_dir), "-DCMAKE_BUILD_TYPE=Release",
         f"-DPython3_EXECUTABLE={sys.executable}"],
        [cmake, "--build", str(build_dir), "--parallel", "2"],
    ]
    for cmd in steps:
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise FmuBuildError(
                f"FMU build failed in '{' '.join(cmd)}':\n{proc.stdout}\n{proc.stderr}")
        if not quiet:
            print(proc.stdout, end="")
    fmu = build_dir / f"{MODEL_IDENTIFIER}.fmu"
    if not fmu.exists():
        raise FmuBuildError(f"the build finished but {fmu} was not written")
    return fmu


def fmu_path(build: bool = True) -> Path:
    """Return the path of the FMU to simulate.

    ``$SCARA_COSIM_FMU`` wins when set.  Otherwise ``<repository>/build/ScaraSR800.fmu``,
    rebuilt first when it is missing or older than its sources (``build=True``).

    Raises
    ------
    FmuBuildError
        If the FMU is missing and ``build`` is False, or the build fails.
    """
    env = os.environ.get(ENV_FMU)
    if env:
        path = Path(env)
        if not path.exists():
            raise FmuBuildError(f"${ENV_FMU} = {env!r} does not exist")
        return path
    fmu = _default_build_dir() / f"{MODEL_IDENTIFIER}.fmu"
    if fmu.exists() and not _sources_newer_than(fmu):
        return fmu
    if not build:
        raise FmuBuildError(f"{fmu} is missing or stale; run './dev.sh build-fmu'")
    print(f"scara-cosim: building {fmu} from fmu_src/ ...", file=sys.stderr)
    return build_fmu(quiet=True)


def main(argv: list[str] | None = None) -> int:
    """Command ``python -m scara_cosim.fmi.build``: build the FMU, print its path."""
    parser = argparse.ArgumentParser(prog="python -m scara_cosim.fmi.build",
                                     description="Build build/ScaraSR800.fmu from fmu_src/.")
    parser.add_argument("--build-dir", default=None, help="CMake build folder (default build/)")
    parser.add_argument("--quiet", action="store_true", help="print only the FMU path")
    args = parser.parse_args(argv)
    try:
        path = build_fmu(args.build_dir, quiet=args.quiet)
    except FmuBuildError as exc:
        print(f"scara-cosim: {exc}", file=sys.stderr)
        return 1
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
