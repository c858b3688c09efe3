"""The FMU is resolved once, at the top: a reproduction given an FMU never looks for the default one."""

import json
import shutil

import pytest

from scara_cosim.app.orchestration import run_reproduction
from scara_cosim.fmi.build import ENV_FMU, FmuBuildError
from scara_cosim.fmi.build import fmu_path as default_fmu
from scara_cosim.fmi.build import resolve_fmu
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
