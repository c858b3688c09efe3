"""A controller FMU's own variables logged by both loops, import paths in sweep specs on Dask, its uncertainty runs and its logs' file names."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from scara_cosim import load_results
from scara_cosim.app.cli import main
from scara_cosim.sim import FmuController, SignalLog, simulate
from scara_cosim.sim.signal_log import LOGGED_PREFIX
from scara_cosim.study.experiments import log_file_names
from scara_cosim.sweep import SpecError, parse_spec, read_runs
from support.controller_fmus import MODEL_NAME, edited_description

ROOT = Path(__file__).resolve().parents[1]
#: What the variant "logged" can log: its torques and its two declared errors.
LOGGABLE = "['tau1', 'tau2', 'e1', 'ed1']"
#: A law of one's own in a module of the user's folder: the registry's PD by another name
#: (a subclass, so the same law and the same operations: the FMU's numbers bit for bit).
OWN_MODULE = '''"""A PD of one's own, beside the sweep's spec."""
from scara_cosim.control.joint_space import PD


class MyPD(PD):
    name = "my-pd"
    label = "My PD"
'''


def _cli(args, cwd, env=None):
    """The command line in a fresh process, as a user runs it."""
    return subprocess.run([sys.executable, "-m", "scara_cosim.app.cli", *args], cwd=cwd,
                          env=env or dict(os.environ, MPLBACKEND="Agg"), capture_output=True,
                          text=True, timeout=600)


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_both_loops_log_its_variables_bit_for_bit_as_the_logs_own_errors(controller_fmus,
                                                                         fmi_version):
    """e1 = q1d - q1 and ed1 = q1d_dot - qd1 computed in C from the inputs the master set
    are the signal log's own e1 and ed1 (the same subtraction of the same doubles); tau1
    read beside them is the torque the plant got (no saturation)."""
    fmu = controller_fmus("logged", fmi_version)
    runs = {s: simulate(FmuController(fmu, log_variables=("e1", "ed1", "tau1")), 2.0, stepper=s)
            for s in ("python", "compiled")}
    python, compiled = runs["python"].log, runs["compiled"].log
    assert (runs["python"].stepper, runs["compiled"].stepper) == ("python", "compiled")
    assert python.logged.shape == (2001, 3) and python.logged_names == ("e1", "ed1", "tau1")
    assert np.array_equal(python.logged, compiled.logged)
    for name in ("e1", "ed1", "tau1"):
        assert np.array_equal(python.column(LOGGED_PREFIX + name), python.column(name))
    # logging changes nothing else of the run
    plain = simulate(FmuController(fmu), 2.0, stepper="compiled").log
    assert np.array_equal(plain.outputs, compiled.outputs)
    assert plain.logged.shape == (2001, 0) and plain.header() == SignalLog.column_names()


def test_a_run_that_stops_keeps_the_rows_it_logged_in_both_loops(controller_fmus):
    fmu = controller_fmus("logged")
    runs = [simulate(FmuController(fmu, {"nan_at": 0.5}, log_variables=("e1",)), 2.0,
                     stepper=s) for s in ("python", "compiled")]
    assert [r.status for r in runs] == ["diverged", "diverged"]
    assert len(runs[0].log) == 500 and runs[0].log.logged.shape == (500, 1)
    assert np.array_equal(runs[0].log.logged, runs[1].log.logged)
    assert np.array_equal(runs[0].log.column("controller.e1"), runs[0].log.column("e1"))


def test_run_and_experiment_write_them_as_csv_columns_that_load_results_reads(
        controller_fmus, tmp_path):
    fmus = [str(controller_fmus("logged", v)) for v in (2, 3)]
    proc = _cli(["run", "--controller", fmus[0], "--t-end", "1", "--quiet", "--log-variables",
                 "e1,ed1", "--csv", "run.csv"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    frame = pd.read_csv(tmp_path / "run.csv")
    assert list(frame.columns) == [*SignalLog.column_names(), "controller.e1", "controller.ed1"]
    assert np.array_equal(frame["controller.e1"], frame["e1"])  # written with 17 digits
    proc = _cli(["experiment", "1", "--quick", "--workers", "1", "--quiet", "--out", "out",
                 "--controllers", f"pd,{fmus[0]},{fmus[1]}", "--log-variables", "ed1"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "out"
    # two FMUs of one model name: the second is numbered; the law keeps its key's name
    names = {"pd": "experiment1_pd.csv", fmus[0]: f"experiment1_{MODEL_NAME}.csv",
             fmus[1]: f"experiment1_{MODEL_NAME}-2.csv"}
    assert {k: v["log"] for k, v in json.loads((out / "table1.json").read_text()).items()} \
        == names
    assert sorted(p.name for p in out.glob("*.csv")) == sorted(names.values())
    runs = load_results(out).experiment1
    for fmu in fmus:
        log = runs[fmu].log
        assert np.array_equal(log["controller.ed1"], log["ed1"])
        assert np.array_equal(log["x"], runs["pd"].log["x"])
    assert "controller.ed1" not in runs["pd"].log.columns


def test_names_it_cannot_log_exit_2_naming_them_and_what_it_has(controller_fmus, tmp_path,
                                                                capsys):
    fmu = str(controller_fmus("logged"))
    proc = _cli(["run", "--controller", fmu, "--t-end", "1", "--log-variables", "e1,z9"],
                tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.splitlines()[-1] == (
        f"scara-cosim run: error: --log-variables: controller FMU {fmu}: no variable 'z9' to "
        f"log; the variables it can log (real outputs and locals) are {LOGGABLE}")
    integer = edited_description(fmu, tmp_path, lambda t: t.replace(
        'description="q1d - q1">\n      <Real/>', 'description="q1d - q1">\n      <Integer/>'))
    cases = [
        (["--controller", fmu, "--log-variables", "kp1"],
         f"controller FMU {fmu}: variable 'kp1' is a parameter, not an output or a local; "
         f"the variables it can log (real outputs and locals) are {LOGGABLE}"),
        (["--controller", fmu, "--log-variables", "q1"],
         f"controller FMU {fmu}: variable 'q1' is an input, not an output or a local"),
        (["--controller", fmu, "--log-variables", "e1,e1"],
         f"controller FMU {fmu}: variable(s) ['e1'] named twice to log"),
        (["--controller", str(integer), "--log-variables", "e1"],
         f"controller FMU {integer}: variable 'e1' is of type Integer, not a real scalar; "
         "the variables it can log (real outputs and locals) are ['tau1', 'tau2', 'ed1']"),
        (["--controller", "pd", "--log-variables", "e1"],
         "--log-variables e1: none of the controllers (pd) is a controller FMU, and only a "
         "controller FMU has variables to log"),
    ]
    for args, message in cases:
        with pytest.raises(SystemExit) as exit_:
            main(["run", "--t-end", "1", "--quiet", *args])
        assert exit_.value.code == 2
        assert message in capsys.readouterr().err
    with pytest.raises(ValueError, match="no variable 'z9' to log"):
        FmuController(fmu, log_variables=["z9"])


def test_log_names_follow_model_names_and_number_a_name_taken(monkeypatch):
    """Laws keep their key's name whatever comes first; FMUs are numbered in order."""
    models = {"a/one.fmu": "pd", "b/two.fmu": "Ctl", "c/three.fmu": "Ctl", "d/x y.fmu": "my ctl"}
    # what log_file_names reads of an FMU: its model name
    monkeypatch.setattr("scara_cosim.study.experiments.controller_model_name",
                        lambda path: models[path])
    keys = ["a/one.fmu", "pd", "b/two.fmu", "mod:Cls", "c/three.fmu", "d/x y.fmu"]
    names = log_file_names("experiment2", keys)
    assert names == {"a/one.fmu": "experiment2_pd-2.csv", "pd": "experiment2_pd.csv",
                     "b/two.fmu": "experiment2_Ctl.csv", "mod:Cls": "experiment2_mod-Cls.csv",
                     "c/three.fmu": "experiment2_Ctl-2.csv", "d/x y.fmu": "experiment2_my-ctl.csv"}


def test_a_spec_refuses_an_import_path_that_does_not_import():
    with pytest.raises(SpecError) as refused:
        parse_spec('name = "x"\ncontrollers = ["pd", "no_such_module_here:Law"]\n'
                   "samples = 1\nseed = 1\nt_end = 0.5\n")
    assert str(refused.value).startswith(
        "controllers: controller 'no_such_module_here:Law': cannot import module "
        "'no_such_module_here': ModuleNotFoundError")


def test_a_sweep_runs_an_import_path_beside_the_fmu_on_two_local_workers(controller_fmus,
                                                                         tmp_path):
    """The user's folder holds the spec and the module; ``python -m`` puts the folder on
    this process's path (no PYTHONPATH), and the local cluster's workers import the module
    from it: the Python twin's rows are the FMU's, noise and saturation included."""
    fmu = str(controller_fmus("feedthrough"))
    (tmp_path / "my_laws.py").write_text(OWN_MODULE)
    (tmp_path / "spec.toml").write_text(f"""
name = "twin"
controllers = ["{fmu}", "my_laws:MyPD"]
samples = 3
seed = 5
t_end = 1.0
[uncertain.fc1]
distribution = "uniform"
low = 0.8
high = 1.2
[noise]
q = 1e-4
qd = 1e-3
[limits]
tau = [15.0, 8.0]
""")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = _cli(["sweep", "run", "spec.toml", "--out", "out", "--workers", "2", "--quiet"],
                tmp_path, dict(env, MPLBACKEND="Agg"))
    assert proc.returncode == 0, proc.stderr
    manifest = json.loads((tmp_path / "out" / "sweep.json").read_text())
    assert manifest["last_session"]["scheduler"] == "LocalCluster(2 workers)"
    rows = read_runs(tmp_path / "out").set_index(["controller", "sample"])
    index = ["fc1", "status", "ise_x", "ise_y", "itse_x", "itse_y", "max_error"]
    assert len(rows.loc["my_laws:MyPD"]) == 3
    assert rows.loc["my_laws:MyPD", index].equals(rows.loc[fmu, index])


def test_reproduce_runs_the_users_controllers_in_the_uncertainty_study(foreign_reproduction):
    """The quick reproduction shared with tests/test_controller_fmus.py: pd, an own law by
    import path, a PD FMU and a delayed one; the sweep keeps pd of its spec and adds the
    three, each on the same samples, the FMU's rows the PD's bit for bit."""
    run = foreign_reproduction
    folder = run.out / "uncertainty"
    keys = ["pd", run.own, run.fmu, str(run.delayed)]
    assert json.loads((folder / "sweep.json").read_text())["spec"]["controllers"] == keys
    assert [c["key"] for c in json.loads((folder / "summary.json").read_text())
            ["controllers"]] == keys
    rows = read_runs(folder).set_index(["controller", "sample"])
    index = ["status", "ise_x", "ise_y", "itse_x", "itse_y", "max_error"]
    for key in (run.own, run.fmu):
        assert rows.loc[key, index].equals(rows.loc["pd", index])
    # the logs of the two FMUs of one model name, and load_results reading them back
    table1 = json.loads((run.out / "table1.json").read_text())
    assert (table1[run.fmu]["log"], table1[str(run.delayed)]["log"]) == (
        f"experiment1_{MODEL_NAME}.csv", f"experiment1_{MODEL_NAME}-2.csv")
    runs = load_results(run.out).experiment1
    assert np.array_equal(runs[run.fmu].log["x"], runs["pd"].log["x"])
    assert not np.array_equal(runs[str(run.delayed)].log["x"], runs["pd"].log["x"])
