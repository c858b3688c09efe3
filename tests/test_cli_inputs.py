"""Inputs a user may type that nobody checked: each is refused with one line naming the value, from the shell."""

import json
import os
import re
import stat
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from scara_cosim.app.cli import main
from scara_cosim.model import fp_ceiling

ROOT = Path(__file__).resolve().parent.parent


def _cli(*argv, cwd=None, timeout=60):
    """``scara-cosim ARGV`` as a user runs it: its exit code, stdout and stderr lines."""
    done = subprocess.run([sys.executable, "-m", "scara_cosim.app.cli", *map(str, argv)],
                          capture_output=True, text=True, cwd=cwd, timeout=timeout)
    return done.returncode, done.stdout, done.stderr.splitlines()


def _refusal(err: list[str], command: str) -> str:
    """The error line of a refusal: two lines, the command's own usage then its error."""
    assert len(err) == 2, err
    assert err[0].startswith(f"usage: scara-cosim {command} [-h]"), err[0]
    assert err[1].startswith(f"scara-cosim {command}: error: "), err[1]
    return err[1].removeprefix(f"scara-cosim {command}: error: ")


# -- logs larger than the machine's memory -------------------------------------------------

def _available() -> int:
    with open("/proc/meminfo", encoding="ascii") as meminfo:
        return next(int(line.split()[1]) * 1024 for line in meminfo
                    if line.startswith("MemAvailable:"))


@pytest.mark.parametrize("flags, named, steps", [
    (["--t-end", "1e7"], "--t-end 1e+07 with --dt 0.001", 1e10),
    (["--t-end", "130", "--dt", "1e-12"], "--t-end 130 with --dt 1e-12", 1.3e14)])
def test_a_run_whose_log_cannot_fit_in_memory_is_refused_before_it_starts(flags, named, steps):
    """1e10 steps of 8 float64 columns alone are 640 GB: far above any machine here."""
    assert steps * 8 * 8 > _available()
    code, out, err = _cli("run", "--controller", "pd", "--quiet", *flags, timeout=30)
    line = _refusal(err, "run")
    assert code == 2 and out == ""
    assert line.startswith(f"{named} is {steps:.3g} steps: the logs would need about ")
    assert "of memory and this machine has" in line


def test_a_sweep_spec_whose_runs_cannot_fit_in_memory_is_refused(tmp_path):
    spec = tmp_path / "long.toml"
    spec.write_text('name = "long"\ncontrollers = ["pd"]\nsamples = 2\nseed = 1\n'
                    't_end = 1.0e7\n', encoding="utf-8")
    code, _, err = _cli("sweep", "run", spec, "--out", tmp_path / "out", "--workers", "2")
    line = _refusal(err, "sweep run")
    assert code == 2 and "t_end = 1e+07 with dt = 0.001 is 1e+10 steps each, 2 runs at once" \
        in line
    assert not (tmp_path / "out").exists()  # refused before the folder was made


def test_analyse_with_a_tiny_dt_is_refused_before_it_starts(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["analyse", "--quick", "--dt", "1e-9", "--out", str(tmp_path / "ana")])
    err = capsys.readouterr().err.splitlines()
    assert exit_info.value.code == 2
    assert "--dt 1e-09 (the check runs of 13 s) is 1.3e+10 steps" in _refusal(err, "analyse")


# -- times and factors outside their bounds --------------------------------------------------

@pytest.mark.parametrize("value, why", [
    ("-5", "argument --t-perturb: --t-perturb '-5' must be a finite number >= 0"),
    ("nan", "argument --t-perturb: --t-perturb 'nan' must be a finite number >= 0"),
    ("5", "--t-perturb 5 is after --t-end 1: the perturbation must start within the run")])
def test_run_refuses_a_perturbation_outside_the_run(value, why):
    code, out, err = _cli("run", "--controller", "pd", "--t-end", "1", "--t-perturb", value)
    assert code == 2 and out == "" and _refusal(err, "run") == why


def test_run_refuses_a_perturbation_time_given_as_a_plant_parameter_after_the_end():
    code, _, err = _cli("run", "--controller", "pd", "--t-end", "1", "--plant", "t_perturb=3")
    assert code == 2 and _refusal(err, "run").startswith("--t-perturb 3 is after --t-end 1")


def test_export_ssp_refuses_an_fp_at_or_beyond_the_ceiling(tmp_path):
    """The ceiling is where det M reaches 0 for some q2 (169.56, docs/model.md); at it and
    beyond, the plant of the SSP could not start."""
    ceiling = fp_ceiling()
    assert 169.5 < ceiling < 169.6
    for fp in ("500", f"{ceiling!r}"):
        code, _, err = _cli("export", "ssp", "--controller", "pd", "--fp", fp,
                            "--out", tmp_path / "loop.ssp")
        assert code == 2 and _refusal(err, "export ssp") == (
            f"--fp {float(fp):g} must be below 169.56, the ceiling where M stops being "
            "positive definite (docs/model.md)")
    # just below, the next check speaks: the FP passed
    code, _, err = _cli("export", "ssp", "--controller", "pd", "--fp", "169.5",
                        "--out", tmp_path / "loop.zip")
    assert code == 2 and _refusal(err, "export ssp").endswith("must end with .ssp")
    assert not (tmp_path / "loop.ssp").exists()


@pytest.mark.parametrize("flags, why", [
    (["--t-perturb", "-1"], "argument --t-perturb: --t-perturb '-1' must be a finite number >= 0"),
    (["--t-end", "10", "--t-perturb", "20"],
     "--t-perturb 20 is after --t-end 10: the perturbation must start within the experiment")])
def test_export_ssp_refuses_a_perturbation_outside_the_experiment(flags, why, tmp_path):
    code, _, err = _cli("export", "ssp", "--controller", "pd", *flags,
                        "--out", tmp_path / "loop.ssp")
    assert code == 2 and _refusal(err, "export ssp") == why


# -- output files -------------------------------------------------------------------------------

def test_a_csv_below_a_file_says_the_file_is_no_folder(tmp_path):
    (tmp_path / "a").write_text("a plain file\n")
    code, _, err = _cli("run", "--controller", "pd", "--t-end", "0.01", "--quiet",
                        "--csv", "a/x.csv", cwd=tmp_path)
    assert code == 2 and _refusal(err, "run") == (
        f"--csv 'a/x.csv' cannot be written: {str(tmp_path / 'a')!r} is a file, not a folder")


def test_a_json_through_a_symlink_to_a_full_device_is_one_line_and_exit_1(tmp_path):
    """/dev/full takes no byte (ENOSPC). The link is in tmp: even a writer that replaced
    what the path names would leave /dev/full alone."""
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full on this system")
    link = tmp_path / "result.json"
    link.symlink_to("/dev/full")
    code, out, err = _cli("run", "--controller", "pd", "--t-end", "0.01", "--quiet",
                          "--json", link)
    assert code == 1 and out.startswith("pd: ok\n")
    assert err == [f"scara-cosim: --json {str(link)!r} could not be written: "
                   "No space left on device"]
    assert link.is_symlink() and os.readlink(link) == "/dev/full"
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)
    assert list(tmp_path.iterdir()) == [link]  # no temporary file left


def test_a_csv_to_a_full_device_keeps_the_json_written_before_it(tmp_path):
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full on this system")
    link = tmp_path / "log.csv"
    link.symlink_to("/dev/full")
    code, _, err = _cli("run", "--controller", "pd", "--t-end", "0.01", "--quiet",
                        "--json", tmp_path / "r.json", "--csv", link)
    assert code == 1 and len(err) == 1 and "No space left on device" in err[0]
    assert json.loads((tmp_path / "r.json").read_text())["status"] == "ok"
    assert link.is_symlink() and sorted(p.name for p in tmp_path.iterdir()) == ["log.csv",
                                                                                "r.json"]


def test_a_fifo_is_written_through_never_replaced(tmp_path):
    fifo = tmp_path / "result.json"
    os.mkfifo(fifo)
    got = []

    def read():
        while True:  # until a writer has written something (a probe may open it empty)
            with open(fifo, encoding="utf-8") as f:
                got.append(f.read())
            if got[-1]:
                return

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    code, _, err = _cli("run", "--controller", "pd", "--t-end", "0.01", "--quiet",
                        "--json", fifo)
    assert code == 0 and err == []
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)  # still the pipe
    reader.join(10)
    assert json.loads(got[-1])["status"] == "ok"


def test_a_symlink_to_a_file_keeps_the_link_and_replaces_its_target(tmp_path):
    target = tmp_path / "kept" / "result.json"
    target.parent.mkdir()
    target.write_text("old\n")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    code, _, _ = _cli("run", "--controller", "pd", "--t-end", "0.01", "--quiet", "--json", link)
    assert code == 0 and link.is_symlink() and os.readlink(link) == str(target)
    assert json.loads(target.read_text())["status"] == "ok"


def test_a_csv_that_fails_half_way_leaves_the_previous_file(tmp_path, monkeypatch):
    from scara_cosim.sim import SignalLog

    log = SignalLog.from_arrays(np.arange(3.0), np.zeros((3, 12)), np.zeros((3, 6)),
                                np.zeros((3, 2)))
    path = tmp_path / "log.csv"
    path.write_text("the previous log\n")
    real = np.savetxt

    def half(f, *args, **kwargs):
        f.write("time,xd\n0,")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savetxt", half)
    with pytest.raises(OSError):
        log.to_csv(path)
    assert path.read_text() == "the previous log\n" and os.listdir(tmp_path) == ["log.csv"]
    monkeypatch.setattr(np, "savetxt", real)
    log.to_csv(path)
    assert path.read_text().splitlines()[0].startswith("time,")


def test_a_run_that_fails_to_start_leaves_no_json(tmp_path):
    """FP = 1e9 from t = 0: the plant refuses to initialise; no run, no file."""
    code, _, err = _cli("run", "--controller", "pd", "--fp", "1e9", "--t-end", "1",
                        "--json", tmp_path / "r.json", "--csv", tmp_path / "new" / "r.csv")
    assert code == 1 and len(err) == 1
    assert list(tmp_path.iterdir()) == []


def test_a_controller_fmu_that_ends_the_process_leaves_no_json(tmp_path, controller_fmus):
    crash = controller_fmus(variant="crash")
    code, _, _ = _cli("run", "--controller", crash, "--t-end", "0.1", "--quiet",
                      "--json", tmp_path / "r.json")
    assert code != 0 and not (tmp_path / "r.json").exists()


# -- the sub-command's usage -------------------------------------------------------------------

@pytest.mark.parametrize("command, argv, why", [
    ("run", ["--controller", "pd", "--t-end", "0.0001"], "--t-end 0.0001 must be >= --dt 0.001"),
    ("run", ["--controller", "nobody"], "nobody"),
    ("experiment", ["1", "--controllers", "nobody", "--out", "{tmp}"], "nobody"),
    ("analyse", ["--robustness", "{tmp}/none.json", "--out", "{tmp}"], "none.json"),
    ("reproduce", ["--tuned", "{tmp}/none", "--out", "{tmp}"], "none"),
    ("export controller", ["nobody", "--out", "{tmp}/x.fmu"], "nobody"),
])
def test_a_handler_refusal_prints_the_sub_commands_usage(command, argv, why, tmp_path):
    code, _, err = _cli(*command.split(), *[a.replace("{tmp}", str(tmp_path)) for a in argv])
    assert code == 2 and why in _refusal(err, command)
    assert not re.search(r"\{run,experiment", "\n".join(err))  # not the top-level usage


# -- what the hostile-argument search found (tests/test_cli_hostile.py) ------------------------

def test_a_tuned_folder_whose_tune_json_is_no_study_is_refused(tmp_path):
    (tmp_path / "tune.json").write_text("[]\n")
    code, _, err = _cli("reproduce", "--quick", "--tuned", tmp_path, "--out", tmp_path / "out")
    assert code == 2 and _refusal(err, "reproduce") == (
        f"--tuned {str(tmp_path)!r}: {str(tmp_path / 'tune.json')!r} is not a tune.json: "
        "no 'name'")


@pytest.mark.parametrize("text, why", [("[1, 2]\n", "not an object of controller keys"),
                                       ('{"pd": {"fp_tolerated": "high"}}\n',
                                        "'pd' has no number fp_tolerated")])
def test_a_robustness_file_of_another_shape_is_refused_before_the_analysis(text, why, tmp_path,
                                                                          capsys):
    """The analysis reads the file at its end, minutes later: it is checked first (the
    analysis itself is replaced here by one that fails the test if it is reached)."""
    from support.hostile_cli import Reached, guarded

    (tmp_path / "rob.json").write_text(text)
    with guarded(), pytest.raises(SystemExit) as exit_info:
        try:
            main(["analyse", "--quick", "--robustness", str(tmp_path / "rob.json"),
                  "--out", str(tmp_path / "ana")])
        except Reached:
            pytest.fail("the analysis started with a robustness.json it cannot read")
    err = capsys.readouterr().err.splitlines()
    assert exit_info.value.code == 2
    assert _refusal(err, "analyse") == (
        f"--robustness {str(tmp_path / 'rob.json')!r} is not a robustness.json: {why}")


@pytest.mark.parametrize("make, why", [
    (lambda d: "x" * 300, "File name too long"),
    (lambda d: os.symlink(d / "loop", d / "loop") or d / "loop", "Too many levels of symbolic links")])
def test_a_json_path_that_cannot_name_a_file_is_refused_before_the_run(make, why, tmp_path):
    path = make(tmp_path)
    code, out, err = _cli("run", "--controller", "pd", "--t-end", "0.01", "--json", path,
                          cwd=tmp_path)
    assert code == 2 and out == ""
    assert _refusal(err, "run") == f"--json {str(path)!r} cannot be written: {why}"


@pytest.mark.parametrize("command", ["sweep run", "tune"])
def test_a_spec_name_too_long_for_the_system_is_one_line(command, tmp_path):
    code, _, err = _cli(*command.split(), "x" * 300, "--out", tmp_path / "out")
    assert code == 2 and f"no spec file {'x' * 300!r}" in _refusal(err, command)


def _guarded_cli(*argv, cwd):
    """``scara-cosim ARGV`` in a process of its own with the commands' work replaced
    (support.hostile_cli): a vector that passed its checks exits 0 at once, not hours on."""
    tests = Path(__file__).resolve().parent
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(tests)])}
    done = subprocess.run([sys.executable, "-m", "support.hostile_cli", *map(str, argv)],
                          capture_output=True, text=True, cwd=cwd, env=env, timeout=60)
    return done.returncode, done.stderr.splitlines()


@pytest.mark.parametrize("command", ["robustness", "reproduce"])
def test_an_fp_tolerance_finer_than_a_double_can_bisect_is_refused(command, tmp_path):
    """Near FP = 169 doubles are 2.8e-14 apart: a bisection to 1e-308 would never end."""
    assert np.spacing(169.0) > 1e-14
    code, err = _guarded_cli(command, "--quick", "--tol", "1e-308", "--out", tmp_path / "o",
                             cwd=tmp_path)
    assert code == 2 and _refusal(err, command) == (
        "argument --tol: --tol '1e-308' must be a finite number >= 1e-09 (a finer bisection "
        "would never end)")


def test_more_workers_than_the_memory_holds_are_refused(tmp_path):
    """A million worker processes of 80 MiB (and their nannies) are some 150 TiB."""
    code, err = _guarded_cli("experiment", "1", "--quick", "--workers", "1000000",
                             "--out", tmp_path / "o", cwd=tmp_path)
    line = _refusal(err, "experiment")
    assert code == 2 and line.startswith(
        "argument --workers: --workers '1000000': 1000000 worker processes would need about "
        "153 TiB of memory (160 MiB each) and this machine has ")


def test_reproduce_docs_in_a_folder_not_made_yet_is_written_at_the_end(tmp_path, monkeypatch):
    """--docs is probed without making its folder (a reproduction that does not end leaves
    nothing behind): the report makes it when it writes the page, whole."""
    from types import SimpleNamespace

    from scara_cosim.app.report_page import sections as report_page

    monkeypatch.setattr(report_page, "collect_report_data", lambda rep: {"tables": 1})
    monkeypatch.setattr(report_page, "build_report", lambda data, out: [])
    monkeypatch.setattr(report_page, "docs_page", lambda data: "# results\n")
    docs = tmp_path / "new" / "docs" / "results.md"
    files = report_page.write_report(SimpleNamespace(out=tmp_path), docs)
    assert files["docs"] == docs and docs.read_text() == "# results\n"
    assert json.loads(docs.with_suffix(".json").read_text()) == {"tables": 1}


def test_a_tune_spec_whose_success_sweep_cannot_fit_in_memory_is_refused(tmp_path):
    (tmp_path / "long.toml").write_text('name = "long"\ncontrollers = ["pd"]\nsamples = 2\n'
                                        'seed = 1\nt_end = 1.0e7\n', encoding="utf-8")
    (tmp_path / "tune.toml").write_text(
        'name = "t"\ncontrollers = ["pd"]\nbudget = 1\nseed = 3\n[gains.pd.kp]\nlow = 10.0\n'
        f'high = 400.0\n[constraints]\nsuccess = {{ spec = "{tmp_path / "long.toml"}", '
        'p = 0.5 }\n', encoding="utf-8")
    code, err = _guarded_cli("tune", tmp_path / "tune.toml", "--out", tmp_path / "o",
                             "--workers", "2", cwd=tmp_path)
    assert code == 2 and "constraints.success.spec's t_end = 1e+07 with dt = 0.001 is 1e+10 " \
        "steps each, 2 runs at once" in _refusal(err, "tune")
