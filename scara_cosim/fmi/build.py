"""Locate the FMUs (FMI 2.0 and 3.0): shipped in the package, or built from fmu_src/ in a checkout.

Installed from a wheel, the FMUs are package data (``scara_cosim/fmus/``, built by
setup.py's build hook with :func:`build_fmu`). In a checkout (editable install) they are
``build/ScaraSR800.fmu`` and ``build/ScaraSR800_fmi3.fmu``, rebuilt when missing or stale;
as a command, ``python -m scara_cosim.fmi.build`` builds them.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

__all__ = ["FmuBuildError", "repository_root", "fmu_path", "resolve_fmu", "built_fmu", "build_fmu",
           "MODEL_IDENTIFIER", "FMU_FILES", "PACKAGED_FMUS", "main"]

MODEL_IDENTIFIER = "ScaraSR800"
ENV_FMU = "SCARA_COSIM_FMU"
MINGW_CC = "x86_64-w64-mingw32-gcc"
#: The file the build writes for each FMI version, and its Windows binary folder.
FMU_FILES = {2: f"{MODEL_IDENTIFIER}.fmu", 3: f"{MODEL_IDENTIFIER}_fmi3.fmu"}
_WINDOWS_FOLDERS = {2: "win64", 3: "x86_64-windows"}
#: Where a wheel carries the FMUs (setup.py writes them there; the checkout has none).
PACKAGED_FMUS = Path(__file__).resolve().parents[1] / "fmus"


class FmuBuildError(RuntimeError):
    """The FMU could not be found or built."""


def repository_root() -> Path:
    """Return the checkout this package was installed from (editable install)."""
    return Path(__file__).resolve().parents[2]


def _default_build_dir() -> Path:
    return repository_root() / "build"


def _in_checkout() -> bool:
    # The FMU sources sit beside the package only in a checkout; an installed package
    # (site-packages) has none, and then uses the FMUs it was shipped with.
    return (repository_root() / "fmu_src" / "CMakeLists.txt").exists()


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


def _platforms(fmu: Path) -> set[str]:
    with zipfile.ZipFile(fmu) as z:
        parts = [name.split("/") for name in z.namelist()]
    return {p[1] for p in parts if len(p) > 2 and p[0] == "binaries"}


def build_fmu(build_dir: Path | None = None, quiet: bool = False) -> Path:
    """Build both FMUs with CMake; return the path of the FMI 2.0 ``ScaraSR800.fmu``.

    The FMI 3.0 ``ScaraSR800_fmi3.fmu`` is written next to it (see :func:`built_fmu`).

    Parameters
    ----------
    build_dir : Path, optional
        CMake build folder, default ``<repository>/build``.
    quiet : bool
        Hide CMake's output unless the build fails.  A missing win64 binary (no MinGW-w64
        cross compiler) is reported on stderr either way; it does not fail the build.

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
    for version, name in FMU_FILES.items():
        fmu = build_dir / name
        if not fmu.exists():
            raise FmuBuildError(f"the build finished but {fmu} was not written")
        if _WINDOWS_FOLDERS[version] not in _platforms(fmu):
            print(f"scara-cosim: {fmu} has Linux binaries only; Windows skipped: no {MINGW_CC} "
                  "found (Debian package gcc-mingw-w64-x86-64) or SR800_WIN64=OFF",
                  file=sys.stderr)
    return build_dir / FMU_FILES[2]


def built_fmu(fmi_version: int = 2, build: bool = True) -> Path:
    """Return the default FMU of FMI version 2 or 3 (``$SCARA_COSIM_FMU`` aside).

    Installed from a wheel (no ``fmu_src/`` beside the package), the FMU shipped in
    :data:`PACKAGED_FMUS`. In a checkout, the one in ``<repository>/build``: both are
    rebuilt first when either is missing or older than its sources (``build=True``).

    Raises
    ------
    FmuBuildError
        If ``fmi_version`` is not 2 or 3, the FMU is missing and ``build`` is False, the
        build fails, or an installed package lacks its FMU.
    """
    if fmi_version not in FMU_FILES:
        raise FmuBuildError(f"fmi_version = {fmi_version!r}: the project builds FMI 2 and 3")
    if not _in_checkout():
        shipped = PACKAGED_FMUS / FMU_FILES[fmi_version]
        if not shipped.exists():
            raise FmuBuildError(f"{shipped} is missing and there is no fmu_src/ to build it "
                                f"from: reinstall scara-cosim, or set ${ENV_FMU}")
        return shipped
    fmus = [_default_build_dir() / name for name in FMU_FILES.values()]
    if all(f.exists() and not _sources_newer_than(f) for f in fmus):
        return _default_build_dir() / FMU_FILES[fmi_version]
    if not build:
        raise FmuBuildError(f"{' or '.join(map(str, fmus))} is missing or stale; "
                            "run './dev.sh build-fmu'")
    print(f"scara-cosim: building the FMUs in {_default_build_dir()} from fmu_src/ ...",
          file=sys.stderr)
    build_fmu(quiet=True)
    return _default_build_dir() / FMU_FILES[fmi_version]


def fmu_path(build: bool = True, fmi_version: int = 2) -> Path:
    """Return the path of the FMU to simulate.

    ``$SCARA_COSIM_FMU`` wins when set (an FMI 2.0 or 3.0 FMU of this plant), whatever
    ``fmi_version`` says.  Otherwise the default FMU of ``fmi_version`` (:func:`built_fmu`):
    the one installed with the package, or in a checkout ``<repository>/build``'s, rebuilt
    first when it is missing or older than its sources (``build=True``).

    Raises
    ------
    FmuBuildError
        If the FMU is missing and ``build`` is False, or the build fails.

    See Also
    --------
    resolve_fmu : the FMU an ``fmu=`` argument means.
    built_fmu : the checkout's (or the package's) FMU, whatever the environment says.

    Examples
    --------
    >>> from scara_cosim.fmi import fmu_path
    >>> fmu_path().name
    'ScaraSR800.fmu'
    """
    env = os.environ.get(ENV_FMU)
    if env:
        path = Path(env)
        problem = _not_the_plant(path)
        if problem:
            raise FmuBuildError(f"${ENV_FMU} = {env!r} {problem}")
        return path
    return built_fmu(fmi_version, build)


def _not_the_plant(path: Path) -> str | None:
    """What is wrong with ``path`` as an FMU of this plant, or None: it must be a zip
    whose modelDescription.xml names the model ``ScaraSR800`` (read without fmpy)."""
    import re

    if not path.is_file():
        return "does not exist" if not path.exists() else "is not a file"
    try:
        with zipfile.ZipFile(path) as z:
            head = z.read("modelDescription.xml")[:4096].decode("utf-8", "replace")
    except zipfile.BadZipFile:
        return "is not an FMU: not a zip archive"
    except KeyError:
        return "is not an FMU: the archive has no modelDescription.xml"
    except OSError as exc:
        return f"cannot be read: {exc.strerror or exc}"
    except Exception as exc:  # zlib's, an unknown compression: a damaged archive
        return f"is not an FMU: not a readable zip archive ({exc})"
    name = re.search(r'<fmiModelDescription\b[^>]*\smodelName="([^"]*)"', head)
    if name is None or name.group(1) != MODEL_IDENTIFIER:
        found = "no modelName" if name is None else f"modelName {name.group(1)!r}"
        return f"is not the SCARA plant FMU: its modelDescription.xml has {found}, not " \
               f"{MODEL_IDENTIFIER!r}"
    return None


def resolve_fmu(fmu: str | Path | None) -> Path:
    """``fmu`` itself, or :func:`fmu_path` when it is None: the one place the default applies.

    The order, first that applies: the ``fmu`` given, ``$SCARA_COSIM_FMU``, the FMU shipped
    in the package (installed from a wheel), the checkout's ``build/`` (built when needed).

    The CLI resolves the FMU once, at the top, and passes it down; a library call that
    leaves it out gets the default here, in the adapter, and nowhere else.

    See Also
    --------
    fmu_path : the default FMU, which ``None`` resolves to.
    Plant : opens the FMU for co-simulation.

    Examples
    --------
    >>> from scara_cosim.fmi import fmu_path, resolve_fmu
    >>> resolve_fmu(None) == fmu_path()
    True
    """
    return fmu_path() if fmu is None else Path(fmu)


def main(argv: list[str] | None = None) -> int:
    """Command ``python -m scara_cosim.fmi.build``: build both FMUs, print their paths."""
    parser = argparse.ArgumentParser(
        prog="python -m scara_cosim.fmi.build",
        description="Build build/ScaraSR800.fmu (FMI 2.0) and build/ScaraSR800_fmi3.fmu "
                    "(FMI 3.0) from fmu_src/.")
    parser.add_argument("--build-dir", default=None, help="CMake build folder (default build/)")
    parser.add_argument("--quiet", action="store_true", help="print only the FMU paths")
    args = parser.parse_args(argv)
    try:
        path = build_fmu(args.build_dir, quiet=args.quiet)
    except FmuBuildError as exc:
        print(f"scara-cosim: {exc}", file=sys.stderr)
        return 1
    print(path)
    print(path.with_name(FMU_FILES[3]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
