"""The package stands alone: its wheel, installed in a fresh venv, reproduces the study from an empty folder."""

import importlib.util
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

from scara_cosim.fmi.build import FMU_FILES
from scara_cosim.sweep.spec import STUDIES_DIR

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]


def _can_build_wheels() -> bool:
    """What [build-system] requires, here: without build isolation pip uses this interpreter's."""
    has_bdist_wheel = any(importlib.util.find_spec(m) is not None
                          for m in ("setuptools.command.bdist_wheel", "wheel"))
    has_cmake = (Path(sys.executable).parent / "cmake").exists() or shutil.which("cmake")
    return has_bdist_wheel and bool(has_cmake)


def _run(cmd, **kwargs) -> subprocess.CompletedProcess:
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kwargs)
    assert proc.returncode == 0, f"{cmd} exited {proc.returncode}:\n{proc.stdout}\n{proc.stderr}"
    return proc


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel a user builds from the checkout."""
    if not _can_build_wheels():
        pytest.skip("building the wheel without isolation needs setuptools >= 70.1 (or wheel) "
                    "and cmake in this environment: pip install -e '.[test,build]'")
    out = tmp_path_factory.mktemp("wheel")
    _run([sys.executable, "-m", "pip", "wheel", ROOT, "--no-deps", "--no-build-isolation",
          "-q", "-w", out], cwd=ROOT)
    (found,) = out.glob("scara_cosim-*.whl")
    return found


@pytest.fixture(scope="module")
def venv(wheel, tmp_path_factory) -> Path:
    """A fresh venv outside the checkout with the wheel installed, and the dependencies of
    this interpreter visible through a .pth file (no download)."""
    root = tmp_path_factory.mktemp("venv") / "env"
    # The clean environment throughout: a PYTHONPATH naming the checkout would have this
    # pip take the checkout's scara_cosim.egg-info for an installed scara-cosim.
    env = _clean_env(root, tmp_path_factory.mktemp("home"))
    _run([sys.executable, "-m", "venv", root], env=env)
    python = root / "bin" / "python"
    # The wheel before the .pth: this pip must not see the checkout's editable install.
    _run([python, "-m", "pip", "install", "--no-deps", "--no-index", "-q", wheel], env=env)
    site = _run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                env=env)
    ours = {sysconfig.get_paths()[k] for k in ("purelib", "platlib")}
    # A plain path line: its folder joins sys.path, but the .pth files in it (the editable
    # install's finder of the checkout) are not run.
    Path(site.stdout.strip(), "dependencies.pth").write_text("\n".join(sorted(ours)) + "\n")
    return root


def _clean_env(venv: Path, home: Path) -> dict[str, str]:
    """A user's environment: the venv's bin first, no PYTHONPATH, no SCARA_COSIM_FMU."""
    return {"PATH": f"{venv / 'bin'}{os.pathsep}{os.defpath}", "HOME": str(home),
            "LANG": "C.UTF-8"}


def _user(venv: Path, cwd: Path, *cmd, timeout: float = 60) -> subprocess.CompletedProcess:
    """``cmd`` as a user runs it, from the empty folder ``cwd``."""
    return _run(cmd, cwd=cwd, env=_clean_env(venv, cwd), timeout=timeout)


@pytest.fixture()
def empty(tmp_path) -> Path:
    folder = tmp_path / "empty"
    folder.mkdir()
    return folder


def test_the_wheel_carries_the_fmus_and_the_specs(wheel):
    assert not wheel.name.endswith("-none-any.whl"), "native binaries need a platform tag"
    with zipfile.ZipFile(wheel) as z:
        names = {n.split("/", 2)[-1] if ".data/" in n else n: n for n in z.namelist()}
        wheel_info = next(z.read(n) for n in z.namelist() if n.endswith(".dist-info/WHEEL"))
        assert b"Root-Is-Purelib: false" in wheel_info
        assert "scara_cosim/plant_variables.toml" in names
        # every module of the folder analysis/, under the package's name, and nothing else
        shipped = {n for n in names if n.endswith(".py")}
        for module in (ROOT / "analysis").rglob("*.py"):
            assert f"scara_cosim/{module.relative_to(ROOT).as_posix()}" in shipped, module
        assert {n.split("/")[0] for n in shipped} == {"scara_cosim"}, shipped
        for spec in STUDIES_DIR.glob("*.toml"):
            shipped = z.read(names[f"scara_cosim/studies/{spec.name}"])
            assert shipped == spec.read_bytes()
        for fmu in FMU_FILES.values():
            assert f"scara_cosim/fmus/{fmu}" in names
            assert zipfile.is_zipfile(z.open(names[f"scara_cosim/fmus/{fmu}"]))
    assert sorted(p.name for p in STUDIES_DIR.glob("*.toml")) == ["friction_modes.toml",
                                                                  "uncertainty.toml"]


def test_the_package_is_the_venvs_and_the_checkout_is_invisible(venv, empty):
    probe = ("import importlib.util, sys, scara_cosim, scara_cosim.analysis as analysis\n"
             "print(scara_cosim.__file__); print(analysis.__file__)\n"
             "print(any('__editable__' in m for m in sys.modules))\n"
             "print(importlib.util.find_spec('analysis'))\n"
             "print('\\n'.join(sys.path))")
    out = _user(venv, empty, venv / "bin" / "python", "-c", probe).stdout.splitlines()
    assert all(Path(f).resolve().is_relative_to(venv.resolve()) for f in out[:2]), out[:2]
    # the analysis is installed inside the package, under the package's name
    assert Path(out[1]).parent.parent == Path(out[0]).parent, out[:2]
    assert out[2] == "False", "the checkout's editable finder was loaded"
    assert out[3] == "None", "the wheel installed a top-level 'analysis'"
    # The dependencies' folder may sit in the checkout (its .venv/); nothing else may.
    deps = {Path(sysconfig.get_paths()[k]).resolve() for k in ("purelib", "platlib")}
    assert not any(p and Path(p).resolve().is_relative_to(ROOT) and Path(p).resolve() not in deps
                   for p in out[4:]), out[4:]


@pytest.mark.parametrize("flags, name", [([], FMU_FILES[2]), (["--fmi", "3"], FMU_FILES[3])])
def test_fmu_path_names_the_installed_fmu(venv, empty, flags, name):
    out = _user(venv, empty, venv / "bin" / "scara-cosim", "fmu-path", *flags).stdout
    path = Path(out.strip())
    assert path.name == name and path.is_file()
    assert path.resolve().is_relative_to(venv.resolve())


def test_reproduce_runs_from_an_empty_folder(venv, empty):
    """Every phase, with the PD alone: what the installed package must find (its FMUs, its
    shipped spec) does not depend on the controllers, and all of them run in the checkout."""
    _user(venv, empty, venv / "bin" / "scara-cosim", "reproduce", "--quick", "--out", "X",
          "--controllers", "pd", "--quiet", timeout=600)
    assert (empty / "X" / "report.html").is_file() and (empty / "X" / "table1.json").is_file()
    assert (empty / "X" / "uncertainty" / "summary.json").is_file()  # the shipped spec ran


def test_a_shipped_study_runs_by_its_name_from_an_empty_folder(venv, empty):
    """No checkout, so no path to give: the installed package finds its own spec."""
    _user(venv, empty, venv / "bin" / "scara-cosim", "sweep", "run", "uncertainty", "--quick",
          "--out", "U", "--quiet", timeout=300)
    summary = json.loads((empty / "U" / "summary.json").read_text())
    assert summary["name"] == "uncertain inertia and friction, noise, saturation"


def test_an_exported_controller_runs_back_as_a_controller_fmu(venv, empty):
    """A user's round trip outside the checkout: export the PD (pythonfmu, hosted by the
    venv's Python), run it as a controller FMU, and get the built-in PD's indexes."""
    cli = venv / "bin" / "scara-cosim"
    _user(venv, empty, cli, "export", "controller", "pd", "--out", "pd.fmu")
    for controller, result in (("pd.fmu", "fmu.json"), ("pd", "pd.json")):
        _user(venv, empty, cli, "run", "--controller", controller, "--t-end", "2", "--quiet",
              "--json", result)
    fmu, pd = (json.loads((empty / f).read_text()) for f in ("fmu.json", "pd.json"))
    assert (fmu["controller"], fmu["coupling"]) == ("pd.fmu", "direct")
    assert (fmu["ise"], fmu["itse"]) == (pd["ise"], pd["itse"])
