"""`scara-cosim fmu-path`: the FMU the other commands would simulate, or one line on stderr."""

import os
import shutil
import subprocess
import sys
import zipfile

import pytest

from scara_cosim.app.cli import main
from scara_cosim.fmi.build import ENV_FMU, built_fmu


@pytest.mark.parametrize("argv, version", [([], 2), (["--fmi", "2"], 2), (["--fmi", "3"], 3)])
def test_it_prints_the_default_fmu_of_each_version(argv, version, monkeypatch, capsys):
    monkeypatch.delenv(ENV_FMU, raising=False)
    assert main(["fmu-path", *argv]) == 0
    out = capsys.readouterr().out
    assert out == f"{built_fmu(version)}\n" and built_fmu(version).is_file()


def test_the_environment_override_wins(tmp_path, monkeypatch, capsys):
    other = tmp_path / "other.fmu"
    shutil.copyfile(built_fmu(2), other)  # the FMI 2.0 plant, whatever --fmi asks for
    monkeypatch.setenv(ENV_FMU, str(other))
    assert main(["fmu-path", "--fmi", "3"]) == 0
    assert capsys.readouterr().out == f"{other}\n"


def test_a_missing_fmu_is_one_line_on_stderr(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv(ENV_FMU, str(tmp_path / "gone.fmu"))
    assert main(["fmu-path"]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1 and "gone.fmu" in captured.err


@pytest.mark.parametrize("value", ["4", "x"])
def test_a_bad_fmi_version_is_a_usage_error_naming_it(value, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["fmu-path", "--fmi", value])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and "--fmi" in err and value in err.splitlines()[-1]
    assert "Traceback" not in err


def _not_a_zip(folder):
    (folder / "notes.fmu").write_text("these are notes, not an FMU\n")
    return folder / "notes.fmu", "is not an FMU: not a zip archive"


def _no_model_description(folder):
    with zipfile.ZipFile(folder / "empty.fmu", "w") as z:
        z.writestr("binaries/readme.txt", "nothing")
    return folder / "empty.fmu", "is not an FMU: the archive has no modelDescription.xml"


def _another_model(folder):
    with zipfile.ZipFile(folder / "bouncing.fmu", "w") as z:
        z.writestr("modelDescription.xml", '<?xml version="1.0"?>\n<fmiModelDescription '
                   'fmiVersion="2.0" modelName="BouncingBall" guid="{1}">'
                   '</fmiModelDescription>\n')
    return folder / "bouncing.fmu", ("is not the SCARA plant FMU: its modelDescription.xml "
                                     "has modelName 'BouncingBall', not 'ScaraSR800'")


def _a_folder(folder):
    return folder, "is not a file"


@pytest.mark.parametrize("make", [_not_a_zip, _no_model_description, _another_model, _a_folder],
                         ids=lambda f: f.__name__.strip("_"))
def test_an_fmu_that_is_not_the_plant_is_one_line_naming_it(make, tmp_path):
    """As a user meets it: the variable set, then a run, from the shell."""
    fmu, why = make(tmp_path)
    done = subprocess.run([sys.executable, "-m", "scara_cosim.app.cli", "run", "--controller",
                           "pd", "--t-end", "0.01", "--quiet"], capture_output=True, text=True,
                          env={**os.environ, ENV_FMU: str(fmu)}, timeout=60)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.splitlines() == [f"scara-cosim: ${ENV_FMU} = {str(fmu)!r} {why}"]
