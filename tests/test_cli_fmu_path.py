"""`scara-cosim fmu-path`: the FMU the other commands would simulate, or one line on stderr."""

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
    other.write_bytes(b"")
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
