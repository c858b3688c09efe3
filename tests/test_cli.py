"""Tests of the scara-cosim command line: argument validation and the run-result JSON of a run."""

import json
import os

import pytest

from scara_cosim.app.cli import main
from scara_cosim.sweep.spec import STUDIES_DIR

__all__ = []


def _fails(argv, capsys, *fragments):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    for text in fragments:
        assert text in err, err
    return err


def test_unknown_controller(capsys):
    _fails(["run", "--controller", "lqr"], capsys, "lqr")


@pytest.mark.parametrize("value", ["0", "-0.001"])
def test_dt_not_positive(capsys, value):
    _fails(["run", "--controller", "pd", "--dt", value], capsys, "--dt", value)


def test_t_end_below_dt(capsys):
    _fails(["run", "--controller", "pd", "--t-end", "0.0005", "--dt", "0.001"], capsys,
           "--t-end", "0.0005")


@pytest.mark.parametrize("value", ["0", "-3"])
def test_fp_not_positive(capsys, value):
    _fails(["run", "--controller", "pd", "--fp", value], capsys, "--fp", value)


def test_fp_not_a_number(capsys):
    _fails(["experiment", "2", "--fp", "abc", "--out", "x"], capsys, "abc")


def test_bad_gain(capsys):
    _fails(["run", "--controller", "pd", "--t-end", "0.01", "--gain", "kq=3"], capsys, "kq")


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write anywhere")
def test_unwritable_out_permissions(capsys, tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    _fails(["experiment", "1", "--quick", "--out", str(locked / "o")], capsys, "--out")


def test_unwritable_out(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    target = str(blocker / "sub")
    _fails(["reproduce", "--quick", "--out", target], capsys, "--out", target)


def test_help_explains_flags(capsys):
    with pytest.raises(SystemExit) as info:
        main(["run", "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    for flag in ("--controller", "--t-end", "--dt", "--fp", "--t-perturb", "--gain",
                 "--json", "--csv", "--quiet"):
        assert flag in out


def test_run_json_has_spec7_keys(tmp_path, capsys):
    out, csv = tmp_path / "r.json", tmp_path / "r.csv"
    code = main(["run", "--controller", "pdg", "--t-end", "0.5", "--json", str(out),
                 "--csv", str(csv), "--quiet", "--gain", "kp=40,20"])
    assert code == 0
    data = json.loads(out.read_text())
    for key in ("controller", "t_end", "dt", "status", "ise", "itse"):
        assert key in data
    assert data["controller"] == "pdg" and data["status"] == "ok"
    assert data["t_end"] == 0.5 and data["dt"] == 0.001
    assert set(data["ise"]) == {"x", "y"} and set(data["itse"]) == {"x", "y"}
    assert "t_fail" not in data
    assert csv.read_text().startswith("time,")
    assert "run pdg [" not in capsys.readouterr().err  # --quiet: no progress bar


def test_run_json_diverged_has_t_fail(tmp_path):
    out = tmp_path / "d.json"
    assert main(["run", "--controller", "pd", "--t-end", "1", "--fp", "300",
                 "--t-perturb", "0.5", "--json", str(out), "--quiet"]) == 0
    data = json.loads(out.read_text())
    assert data["status"] == "diverged"
    assert 0.5 <= data["t_fail"] <= 0.7


def test_progress_in_a_log_is_plain_lines(tmp_path, capsys):
    """stderr that is no terminal (CI logs) gets whole lines, not carriage returns that
    pile up into one long line."""
    assert main(["experiment", "1", "--quick", "--controllers", "pd,pdg", "--workers", "1",
                 "--out", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    assert "\r" not in err
    lines = [line for line in err.splitlines() if line.startswith("experiment 1: ")]
    assert lines and lines[-1].startswith("experiment 1: 2/2 runs (100 %)")
    assert "runs/s" in lines[-1] and "ETA" in lines[-1]


def _free_port():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("command", [
    ["experiment", "1", "--quick", "--controllers", "pd"],
    ["robustness", "--quick", "--controllers", "pd"],
    ["reproduce", "--quick", "--controllers", "pd"],
])
def test_a_scheduler_that_cannot_be_reached_is_named_before_any_run(command, tmp_path, capsys):
    address = f"tcp://127.0.0.1:{_free_port()}"
    out = tmp_path / "out"
    assert main(command + ["--out", str(out), "--scheduler", address, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"cannot reach the Dask scheduler at {address}" in err, err
    assert not any(p.suffix == ".json" for p in out.iterdir())


def test_sweep_with_an_unreachable_scheduler_leaves_no_sweep(tmp_path, capsys):
    address = f"127.0.0.1:{_free_port()}"
    spec = str(STUDIES_DIR / "uncertainty.toml")
    _fails(["sweep", "run", spec, "--quick", "--out", str(tmp_path / "s"), "--scheduler",
            address], capsys, f"cannot reach the Dask scheduler at {address}")
    assert not (tmp_path / "s" / "sweep.json").exists()  # a retry needs no --resume


@pytest.mark.parametrize("flag, value, fragment", [
    ("--workers", "0", "--workers '0' must be >= 1"),
    ("--workers", "two", "--workers 'two' is not an integer"),
    ("--scheduler", "head-node", "'head-node' must look like tcp://HOST:PORT"),
])
def test_bad_engine_flags(flag, value, fragment, tmp_path, capsys):
    argv = ["experiment", "1", "--quick", "--out", str(tmp_path), flag, value]
    if flag == "--scheduler":
        assert main(argv) == 2
        assert fragment in capsys.readouterr().err
    else:
        _fails(argv, capsys, fragment)


def test_version_prints_the_packages_version():
    import subprocess
    import sys

    import scara_cosim

    done = subprocess.run([sys.executable, "-m", "scara_cosim.app.cli", "--version"],
                          capture_output=True, text=True, timeout=60, env=os.environ)
    assert (done.returncode, done.stdout, done.stderr) == (
        0, f"scara-cosim {scara_cosim.__version__}\n", "")


def test_each_command_is_handled_by_its_own_module():
    """Every sub-command's parser sets ``func`` to the ``handle`` of the module that
    registered it, one module per command."""
    import argparse

    from scara_cosim.app.cli.program import COMMANDS, build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    handlers = {name: p.get_default("func") for name, p in sub.choices.items()}
    assert sorted(handlers) == sorted(("run", "experiment", "robustness", "analyse",
                                       "reproduce", "sweep", "tune", "forensics", "fmu-path",
                                       "export", "compare", "animate"))
    assert sorted(handlers.values(), key=id) == sorted((m.handle for m in COMMANDS), key=id)
    for name, handle in handlers.items():
        module = handle.__module__.rsplit(".", 1)[1]
        assert module == name.replace("-", "_"), (name, module)
