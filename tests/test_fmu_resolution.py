"""The FMU is resolved once, at the top (a reproduction given one never looks for the default), and the default is the package's own when installed."""

import json
import shutil

import pytest

from scara_cosim.app.reproduction.phases import run_reproduction
from scara_cosim.fmi import build
from scara_cosim.fmi.build import ENV_FMU, FMU_FILES, FmuBuildError, resolve_fmu
from scara_cosim.fmi.build import fmu_path as default_fmu
from scara_cosim.study.specs import study_specs


def test_the_default_applies_only_where_nothing_is_given(tmp_path, monkeypatch):
    monkeypatch.setenv(ENV_FMU, str(tmp_path / "nowhere.fmu"))
    with pytest.raises(FmuBuildError, match="nowhere.fmu"):
        resolve_fmu(None)
    assert resolve_fmu(tmp_path / "given.fmu") == tmp_path / "given.fmu"


def test_a_reproduction_given_an_fmu_never_resolves_the_default(tmp_path, monkeypatch, fmu_path):
    """The default is made unresolvable, here and in every worker the study starts (they
    inherit the environment): any layer that looked it up would fail the run."""
    copy = tmp_path / "elsewhere" / "plant.fmu"
    copy.parent.mkdir()
    shutil.copyfile(fmu_path, copy)
    monkeypatch.setenv(ENV_FMU, str(tmp_path / "the-default-is-gone.fmu"))
    with pytest.raises(FmuBuildError):
        default_fmu()
    out = tmp_path / "out"
    out.mkdir()
    rep = run_reproduction(out, quick=True, workers=2, specs=study_specs(["pd"]), fmu=str(copy),
                           quiet=True)
    assert rep.table1["pd"].status == "ok"
    assert json.loads((out / "poles.json").read_text())["nominal"]["pd"]["max_real"] < 0.0
    assert (out / "report.html").exists() and (out / "forensics.json").exists()


def _shipped(tmp_path, monkeypatch, *, checkout: bool):
    """The package's FMU folder moved to tmp_path, and the checkout beside the package
    kept (this worktree) or gone (as in site-packages)."""
    shipped = tmp_path / "fmus"
    shipped.mkdir()
    monkeypatch.setattr(build, "PACKAGED_FMUS", shipped)
    if not checkout:
        monkeypatch.setattr(build, "repository_root", lambda: tmp_path / "site-packages")
    monkeypatch.delenv(ENV_FMU, raising=False)
    return shipped


def test_an_installed_package_uses_the_fmus_it_ships(tmp_path, monkeypatch):
    shipped = _shipped(tmp_path, monkeypatch, checkout=False)
    with pytest.raises(FmuBuildError, match="is missing and there is no fmu_src/"):
        default_fmu()  # nothing to build from: never a CMake run in site-packages
    for name in FMU_FILES.values():
        (shipped / name).write_bytes(b"")
    assert default_fmu() == resolve_fmu(None) == shipped / FMU_FILES[2]
    assert default_fmu(fmi_version=3) == build.built_fmu(3) == shipped / FMU_FILES[3]
    monkeypatch.setenv(ENV_FMU, str(tmp_path / "nowhere.fmu"))  # the override still wins
    with pytest.raises(FmuBuildError, match="nowhere.fmu"):
        default_fmu(fmi_version=3)


def test_a_checkout_uses_its_build_folder_even_beside_shipped_fmus(tmp_path, monkeypatch,
                                                                   fmu_path):
    shipped = _shipped(tmp_path, monkeypatch, checkout=True)
    for name in FMU_FILES.values():
        (shipped / name).write_bytes(b"")
    assert default_fmu() == fmu_path == build.repository_root() / "build" / FMU_FILES[2]
    assert default_fmu(fmi_version=3).parent == fmu_path.parent
