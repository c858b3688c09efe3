"""Ctrl-C as a terminal sends it (SIGINT to the whole process group): one line, exit 130, no traceback from any process, none left behind."""

import json

from support.interrupts import Command, session_processes

#: A sweep long enough to be interrupted midway: 20 runs of 20 s, one per task.
SPEC = """
name = "interrupt test"
controllers = ["pd", "id"]
samples = 10
seed = 5
t_end = 20.0

[uncertain.fc1]
distribution = "uniform"
low = 0.8
high = 1.2
"""


def _ended_in_one_line(command: Command) -> str:
    """The command's last stderr line, after checking exit 130, no traceback, no process
    of its session left (Dask's workers and nannies, the drawing process)."""
    code = command.finish()
    err = command.stderr
    assert code == 130, err
    assert "Traceback" not in err and "CancelledError" not in err, err
    assert session_processes(command.proc.pid) == []
    return err.strip().splitlines()[-1]


def test_ctrl_c_ends_a_run_in_one_line():
    run = Command("run", "--controller", "pd", "--t-end", "600", "--stepper", "python")
    run.wait_for("run pd:")
    run.ctrl_c()
    assert _ended_in_one_line(run) == "scara-cosim: interrupted; nothing was written"


def test_ctrl_c_ends_a_sweep_of_two_workers_and_resume_completes_it(tmp_path):
    spec, out = tmp_path / "spec.toml", tmp_path / "s"
    spec.write_text(SPEC)
    sweep = Command("sweep", "run", str(spec), "--out", str(out), "--workers", "2",
                    "--chunk-size", "1")
    sweep.wait_for("sweep 'interrupt test'")
    sweep.ctrl_c()
    line = _ended_in_one_line(sweep)
    assert line.startswith("scara-cosim: interrupted: ") and " of 20 runs stored in " in line
    assert line.endswith("rerun with --resume to continue"), line
    again = Command("sweep", "run", str(spec), "--out", str(out), "--resume", "--quiet")
    assert again.finish() == 0, again.stderr
    manifest = json.loads((out / "sweep.json").read_text())
    assert manifest["status"] == "complete" and manifest["runs"] == 20


def test_ctrl_c_ends_a_quick_reproduction_its_cluster_and_drawing_process(tmp_path):
    out = tmp_path / "r"
    rep = Command("reproduce", "--quick", "--controllers", "pd,id", "--out", str(out))
    rep.wait_for("experiment 2:")  # experiment 1's figures are with the drawing process
    rep.ctrl_c()
    line = _ended_in_one_line(rep)
    assert line == (f"scara-cosim: interrupted: 1 of 8 phases written to {out}/; "
                    "rerun with --resume to continue"), line
    record = json.loads((out / ".scara-cosim.json").read_text())["reproduce"]
    assert list(record["phases"]) == ["experiment 1"] and record["complete"] is False
