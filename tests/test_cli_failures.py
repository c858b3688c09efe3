"""CLI failures end in one line on stderr and a non-zero exit, never a traceback."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from scara_cosim.app.cli import main


def test_a_plant_that_cannot_initialise_is_one_line_and_exit_1(capsys):
    # FP = 1e9 from t = 0: M(q) is not positive definite, the FMU refuses to initialise
    code = main(["run", "--controller", "pd", "--fp", "1e9", "--t-end", "1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1
    assert len(err) == 1 and err[0].startswith("scara-cosim: the plant failed: ")
    assert "not positive definite" in err[0] and "FP in force = 1e+09" in err[0]


def test_from_the_shell_it_is_the_same_line_without_a_traceback():
    done = subprocess.run([sys.executable, "-m", "scara_cosim.app.cli", "run", "--controller",
                           "pd", "--fp", "1e9", "--t-end", "1"], capture_output=True, text=True)
    assert done.returncode == 1
    assert "Traceback" not in done.stderr and len(done.stderr.strip().splitlines()) == 1


RAISER = "support.custom_controller_example:RaisesAtHalfASecond"


def _raise_site() -> str:
    """Where RaisesAtHalfASecond raises, read from its source: what the one line names."""
    from support import custom_controller_example as module

    lines = Path(module.__file__).read_text().splitlines()
    number = next(i for i, line in enumerate(lines, 1)
                  if 'raise ZeroDivisionError("gain schedule' in line)
    return f"custom_controller_example.py:{number} in torque"


def test_a_controller_that_raises_ends_its_run_as_error_with_the_first_line_and_time():
    from support.custom_controller_example import JointPD, RaisesAtHalfASecond
    from scara_cosim.sim.master import simulate

    res = simulate(RaisesAtHalfASecond(), 1.0, stepper="python")
    plain = simulate(JointPD(), 1.0, stepper="python")
    assert (res.status, res.t_fail) == ("error", 0.5)
    assert res.reason == "the controller raised ZeroDivisionError: gain schedule divided by zero"
    n = len(res.log.t)
    assert n == 500  # samples before t = 0.5 s; the one whose torque raised is not logged
    assert np.array_equal(res.log.torque, plain.log.torque[:n])


def test_run_of_a_raising_controller_is_one_line_on_stderr_and_exit_1(capsys):
    code = main(["run", "--controller", RAISER, "--t-end", "1", "--quiet"])
    out, err = capsys.readouterr()
    assert code == 1 and "error at t=0.5 s" in out
    assert err.strip().splitlines() == [
        f"scara-cosim: run {RAISER}: the controller raised ZeroDivisionError: gain schedule "
        f"divided by zero at t=0.5 s ({_raise_site()})"]


def test_a_raising_controller_ends_its_own_run_not_the_experiment(tmp_path, capsys,
                                                                   monkeypatch):
    """On two Dask workers: PD's run finishes and is written beside the error; the
    deterministic exception is raised once, not retried."""
    raises = tmp_path / "raises.log"
    monkeypatch.setenv("RAISES_LOG", str(raises))  # the workers inherit it
    out = tmp_path / "out"
    out.mkdir()
    code = main(["experiment", "1", "--quick", "--controllers", f"pd,{RAISER}", "--workers",
                 "2", "--stepper", "python", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 1 and "Traceback" not in err
    assert [line for line in err.splitlines() if line.startswith("scara-cosim:")] == [
        f"scara-cosim: {RAISER}: the controller raised ZeroDivisionError: gain schedule "
        f"divided by zero at t=0.5 s ({_raise_site()})"]  # named on the worker it ran on
    table = json.loads((out / "table1.json").read_text())
    assert table["pd"]["status"] == "ok" and table[RAISER]["status"] == "error"
    assert table[RAISER]["t_fail"] == 0.5
    assert (out / "experiment1_pd.csv").exists() and (out / "fig4_errors.png").exists()
    assert raises.read_text().splitlines() == ["0.5"]


@pytest.mark.parametrize("argv", [
    ["run", "--controller", "pd", "--t-end", "0.01", "--json", "{blocked}/a.json"],
    ["experiment", "1", "--quick", "--controllers", "pd", "--out", "{blocked}"],
    ["robustness", "--quick", "--controllers", "pd", "--out", "{blocked}"],
    ["analyse", "--quick", "--controllers", "pd", "--out", "{blocked}"],
    ["reproduce", "--quick", "--out", "{blocked}"],
    ["forensics", "--quick", "--rows", "pd", "--out", "{blocked}"],
    ["sweep", "run", "scara_cosim/studies/uncertainty.toml", "--quick", "--out", "{blocked}"],
], ids=lambda argv: " ".join(argv[:2]))
def test_an_unwritable_output_stops_every_command_before_it_runs(argv, tmp_path, capsys,
                                                                  monkeypatch):
    """A path below a plain file cannot be created, even as root."""
    from pathlib import Path

    monkeypatch.chdir(Path(__file__).resolve().parent.parent)  # scara_cosim/studies/ for the sweep
    plain = tmp_path / "a-file"
    plain.write_text("")
    argv = [a.replace("{blocked}", str(plain / "x")) for a in argv]
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and "Traceback" not in err
    assert err.strip().splitlines()[-1].endswith(
        ("is not a writable folder: Not a directory", f"{str(plain)!r} is a file, not a folder"))


def test_a_discarded_first_step_is_a_diverged_result_not_a_failure(capsys):
    # FP = 1e9 from t = 0.5 ms: the plant initialises, then refuses the first step
    code = main(["run", "--controller", "pd", "--fp", "1e9", "--t-perturb", "0.0005",
                 "--t-end", "1", "--quiet"])
    out, err = capsys.readouterr()
    assert code == 0 and err == ""
    assert out.startswith("pd: diverged at t=0.0005 s (fmi2DoStep failed: [DISCARD]")
    # no sample logged after t = 0: no index, said as such in the table, not a number
    assert [line.split() for line in out.splitlines()[1:3]] == [
        ["index", "x", "y", "unit"], ["ISE", "-", "-", "m^2", "s"]]


DIES = "support.custom_controller_example:DiesInAWorker"


def _stderr_lines(err: str) -> list[str]:
    return [line for line in err.splitlines() if line.strip()]


def test_a_worker_that_dies_ends_its_run_as_error_not_the_experiment(tmp_path, capsys):
    """Every worker running the run dies (Dask tries it on others): that run is an error,
    PD's finished run is written beside it, and stderr has one line for it."""
    out = tmp_path / "out"
    out.mkdir()
    code = main(["experiment", "1", "--quick", "--controllers", f"pd,{DIES}", "--workers", "2",
                 "--stepper", "python", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 1 and "Traceback" not in err and "KilledWorker" not in err
    assert _stderr_lines(err) == [
        f"scara-cosim: {DIES}: the worker process running it died 4 times (the controller or "
        "the plant ended the process; nothing of the run was kept) at t=0 s"]
    table = json.loads((out / "table1.json").read_text())
    assert table["pd"]["status"] == "ok" and table[DIES]["status"] == "error"
    assert (out / "experiment1_pd.csv").exists()


def test_robustness_with_a_worker_that_dies_is_one_line_and_exit_1(tmp_path, capsys):
    """Two searches, so that they go to a cluster: the one whose workers die names itself."""
    out = tmp_path / "out"
    out.mkdir()
    code = main(["robustness", "--quick", "--controllers", f"pd,{DIES}", "--workers", "2",
                 "--stepper", "python", "--out", str(out), "--quiet"])
    lines = _stderr_lines(capsys.readouterr().err)
    assert code == 1 and lines == [
        f"scara-cosim: the FP search of {DIES} failed: the worker process running it died 4 times "
        "(the controller or the plant ended the process; nothing of the run was kept)"], lines


def test_the_engine_gives_a_task_whose_workers_died_to_lost_and_goes_on():
    from support.custom_controller_example import ends_a_worker_on_zero

    from scara_cosim.engine import Engine, TaskFailed

    with Engine(2) as engine:
        got = dict(engine.stream(ends_a_worker_on_zero, [(1,), (0,), (2,)],
                                 lost=lambda index, reason: ("lost", index, reason)))
        assert got[0] == 10 and got[2] == 20 and got[1][:2] == ("lost", 1)
        assert "the worker process running it died 4 times" in got[1][2]
        # alone: a task beside it may die with a worker it shares, and be named instead
        with pytest.raises(TaskFailed, match="task 0 failed: the worker process") as info:
            list(engine.stream(ends_a_worker_on_zero, [(0,)]))
        assert info.value.index == 0


def test_a_sweeps_lost_chunk_is_stored_as_error_rows(tmp_path):
    """What the sweep stores for a chunk whose workers died: its runs, as errors."""
    import pyarrow.parquet as pq

    from scara_cosim.sweep import RunStore, SweepSetup, parse_spec, plan_runs
    from scara_cosim.sweep.execute import lost_rows

    spec = parse_spec('name = "lost"\ncontrollers = ["pd"]\nsamples = 2\nseed = 1\n'
                      't_end = 0.2\n[uncertain.fc1]\ndistribution = "uniform"\nlow = 0.9\n'
                      'high = 1.1\n')
    points = tuple(plan_runs(spec))
    store = RunStore(tmp_path, spec)
    store.write(lost_rows(SweepSetup.from_spec(spec, "python"), points, "its workers died"))
    (part,) = store.parts()
    runs = pq.read_table(part, schema=store.schema).to_pandas()
    assert list(runs.status) == ["error", "error"] and set(runs.reason) == {"its workers died"}
    assert sorted(runs.run_id) == sorted(p.run_id for p in points)
