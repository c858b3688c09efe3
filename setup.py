"""Build hook of the scara-cosim wheel: the FMUs built by the project's own CMake build, shipped as package data."""

from __future__ import annotations

import importlib.util
import shutil
import tempfile
from pathlib import Path

from setuptools import find_packages, setup
from setuptools.command.build_py import build_py

try:
    from setuptools.command.bdist_wheel import bdist_wheel  # setuptools >= 70.1
except ImportError:  # an older setuptools with the separate `wheel` package
    from wheel.bdist_wheel import bdist_wheel

__all__ = ["BuildPyWithFmus", "PlatformWheel"]

HERE = Path(__file__).resolve().parent
# analysis/ sits beside scara_cosim/ in the repository (the design card's layout) and is
# installed as scara_cosim.analysis: a layer of this project, not a top-level name that
# another project could claim (docs/architecture.md).
PACKAGE_DIR = {"scara_cosim.analysis": "analysis"}
PACKAGES = find_packages(include=["scara_cosim", "scara_cosim.*"]) + [
    "scara_cosim." + name for name in find_packages(include=["analysis", "analysis.*"])]
# Below the package, where scara_cosim.fmi.build.PACKAGED_FMUS looks for them.
FMU_FOLDER = ("scara_cosim", "fmus")


def _fmu_build_module():
    """scara_cosim/fmi/build.py loaded by its file: importing the package would import its
    runtime dependencies (numpy, ...), which a build environment does not have."""
    spec = importlib.util.spec_from_file_location("_scara_cosim_fmu_build",
                                                  HERE / "scara_cosim" / "fmi" / "build.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class BuildPyWithFmus(build_py):
    """build_py, then both FMUs built from fmu_src/ into the package's ``fmus/`` folder."""

    def run(self) -> None:
        if not self.editable_mode:
            # A module or package deleted from the sources (the top-level analysis/ of
            # earlier versions among them) must not reach the wheel from an earlier build.
            shutil.rmtree(self.build_lib, ignore_errors=True)
        super().run()
        if self.editable_mode:  # an editable install uses the checkout's build/ (dev.sh)
            return
        fmu_build = _fmu_build_module()
        target = Path(self.build_lib, *FMU_FOLDER)
        target.mkdir(parents=True, exist_ok=True)
        # A fresh CMake folder each time: nothing cached from another interpreter or cmake.
        with tempfile.TemporaryDirectory(prefix="scara-cosim-fmu-") as cmake_dir:
            try:
                fmu_build.build_fmu(Path(cmake_dir), quiet=not self.verbose)
            except fmu_build.FmuBuildError as exc:
                raise SystemExit(f"scara-cosim: {exc}") from None
            for name in fmu_build.FMU_FILES.values():
                shutil.copyfile(Path(cmake_dir, name), target / name)

    def get_outputs(self, include_bytecode: bool = True) -> list[str]:
        names = _fmu_build_module().FMU_FILES.values()
        fmus = [str(Path(self.build_lib, *FMU_FOLDER, n)) for n in names]
        return super().get_outputs(include_bytecode) + ([] if self.editable_mode else fmus)


class PlatformWheel(bdist_wheel):
    """A wheel tagged with its platform (the FMUs hold native binaries), for any Python 3."""

    def finalize_options(self) -> None:
        super().finalize_options()
        self.root_is_pure = False

    def get_tag(self) -> tuple[str, str, str]:
        # The binaries are the FMU's, loaded with ctypes: no Python ABI in them.
        return ("py3", "none", super().get_tag()[2])


setup(packages=PACKAGES, package_dir=PACKAGE_DIR,
      cmdclass={"build_py": BuildPyWithFmus, "bdist_wheel": PlatformWheel},
      # setuptools' own folders apart from CMake's build/ of the checkout
      options={"build": {"build_base": "build/python"}})
