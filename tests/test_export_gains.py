"""An exported controller FMU's gains as tunable parameters: named per joint or scalar, set before initialisation and between steps, run and tuned as the built-in law."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from scara_cosim.app import controller_spec, export_controller
from scara_cosim.app.cli import main
from scara_cosim.app.export.gain_parameters import gain_changes, gain_parameters
from scara_cosim.control import make_controller
from scara_cosim.model.controller_interface import (CONTROLLER_INPUT_NAMES,
                                                    CONTROLLER_OUTPUT_NAMES, MEASURED_NAMES)
from scara_cosim.sim import FmuController, simulate

ROOT = Path(__file__).resolve().parents[1]
PER_JOINT = ("lp", "li", "ld", "beta", "delta")


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """``exported(key)``: the study controller ``key`` exported once per module."""
    folder, made = tmp_path_factory.mktemp("exported"), {}

    def get(key: str) -> Path:
        if key not in made:
            made[key] = export_controller(controller_spec(key), folder / f"{key}.fmu")
        return made[key]
    return get


def test_a_gain_per_joint_is_two_parameters_and_a_scalar_gain_one():
    """kp = (a, b) is kp1, kp2; smcd-task's singular_det and damping, which the law keeps
    as one number (reported as a pair of equal values), stay one parameter each."""
    def names(key):
        return [(p.name, p.start) for p in gain_parameters(controller_spec(key))]

    assert names("pd") == [("kp1", 40.0), ("kp2", 40.0), ("kv1", 10.0), ("kv2", 10.0)]
    assert names("pdg") == [("kp1", 40.0), ("kp2", 20.0), ("kv1", 20.0), ("kv2", 14.0)]
    task = dict(names("smcd-task"))
    assert list(task) == [f"{g}{j}" for g in PER_JOINT for j in (1, 2)] + [
        "singular_det", "damping"]
    assert (task["singular_det"], task["damping"]) == (5e-2, 1e-1)
    designed = dict(names("smcd-designed"))
    lp = dict(controller_spec("smcd-designed").gains)["lp"]
    assert designed["lp1"] == designed["lp2"] == lp
    parameters = gain_parameters(controller_spec("smcd-task"))
    assert gain_changes(parameters, {"lp2": 3.0, "damping": 0.2}) == {
        "lp": (0.1, 3.0), "damping": 0.2}
    assert gain_changes(parameters, {"lp1": 0.1}) == {}  # its start: no change


@pytest.mark.parametrize("key", ["pd", "smcd-task"])
def test_the_fmu_declares_them_tunable_with_the_specs_values(exported, key):
    fmu = exported(key)
    assert validate_fmu(str(fmu)) == []
    md = read_model_description(str(fmu))
    declared = [(v.name, float(v.start), v.variability, v.type)
                for v in md.modelVariables if v.causality == "parameter"]
    expected = [(p.name, p.start, "tunable", "Real")
                for p in gain_parameters(controller_spec(key))]
    assert declared == expected
    # the interface's variables keep their places: the parameters come after them
    names = [v.name for v in md.modelVariables]
    assert names[:len(CONTROLLER_INPUT_NAMES) + 2] == [*CONTROLLER_INPUT_NAMES,
                                                       *CONTROLLER_OUTPUT_NAMES]


def test_a_gain_set_between_steps_changes_the_next_torque(exported):
    """In step mode, kp1 = 60 makes the torques of the same inputs the PD's with
    kp = (60, 40), and kv2 = 3 then the PD's with kv = (10, 3), exactly."""
    fmu = exported("pd")
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="c")
    slave.instantiate()
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        u = np.random.default_rng(3).normal(size=len(CONTROLLER_INPUT_NAMES)).tolist()
        slave.setReal([vr[n] for n in CONTROLLER_INPUT_NAMES], u)
        y, r = u[:len(MEASURED_NAMES)], u[len(MEASURED_NAMES):]

        def torque():
            return tuple(slave.getReal([vr[n] for n in CONTROLLER_OUTPUT_NAMES]))

        assert torque() == make_controller("pd").torque(0.0, [], y, r)
        slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
        slave.setReal([vr["kp1"]], [60.0])
        assert slave.getReal([vr["kp1"]]) == [60.0]
        assert torque() == make_controller("pd", kp=(60.0, 40.0)).torque(1e-3, [], y, r)
        slave.doStep(currentCommunicationPoint=1e-3, communicationStepSize=1e-3)
        slave.setReal([vr["kv2"]], [3.0])
        assert torque() == make_controller("pd", kp=(60.0, 40.0), kv=(10.0, 3.0)).torque(
            2e-3, [], y, r)
        assert make_controller("pd").torque(0.0, [], y, r) != torque()  # it changed
    finally:
        slave.terminate()
        slave.freeInstance()


@pytest.mark.parametrize("stepper", ["python", "compiled"])
def test_a_run_with_kp1_is_the_pd_with_the_pair_bit_for_bit(exported, stepper):
    ours = simulate(FmuController(exported("pd"), {"kp1": 60.0}), 3.0, stepper=stepper)
    pd = simulate(make_controller("pd", kp=(60.0, 40.0)), 3.0, stepper=stepper)
    assert ours.status == pd.status == "ok"
    assert np.array_equal(ours.log.outputs, pd.log.outputs)
    assert np.array_equal(ours.log.torque, pd.log.torque)
    assert not np.array_equal(pd.log.torque, simulate(make_controller("pd"), 3.0).log.torque)


def test_a_value_the_law_refuses_ends_the_run_with_the_laws_message(exported):
    run = simulate(FmuController(exported("pd"), {"kv1": -1.0}), 1.0)
    assert run.status == "error"
    assert "kv1=-1.0: controller 'pd': gain kv[0]=-1.0 must be finite and > 0" in run.reason


def _run_cli(args, cwd) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "scara_cosim.app.cli", *args], cwd=cwd,
                          env=env, capture_output=True, text=True, timeout=180)


def test_the_command_line_exports_runs_and_sets_kp1_as_the_pd_pair(tmp_path):
    """``export controller pd`` then ``run --controller pd.fmu --gain kp1=60`` gives the
    numbers of ``run --controller pd --gain kp=60,40`` (its default kp2), digit for digit
    in the JSON; ``--gain kp3=1`` exits 2 listing the parameters."""
    fmu = tmp_path / "pd.fmu"
    proc = _run_cli(["export", "controller", "pd", "--out", str(fmu)], tmp_path)
    assert (proc.returncode, proc.stderr) == (0, ""), proc.stderr
    results = {}
    for name, argv in (("fmu", ["--controller", str(fmu), "--gain", "kp1=60"]),
                       ("pd", ["--controller", "pd", "--gain", "kp=60,40"])):
        out = tmp_path / f"{name}.json"
        proc = _run_cli(["run", *argv, "--t-end", "5", "--quiet", "--json", str(out)], tmp_path)
        assert (proc.returncode, proc.stderr) == (0, ""), proc.stderr
        results[name] = json.loads(out.read_text())
    for index in ("ise", "itse", "iae", "itae", "peak", "rms", "effort", "torque_tv"):
        assert results["fmu"][index] == results["pd"][index], index
    assert results["fmu"]["gains"]["kp1"] == 60.0 and results["fmu"]["gains"]["kp2"] == 40.0
    proc = _run_cli(["run", "--controller", str(fmu), "--gain", "kp3=1"], tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.rstrip().endswith(
        f"controller FMU {fmu}: no parameter 'kp3'; its parameters are "
        "['kp1', 'kp2', 'kv1', 'kv2']"), proc.stderr


def test_tune_asks_the_fmu_the_trials_it_asks_the_pd(exported, tmp_path):
    """The same seed, budget and bounds: [gains."pd.fmu".kp1] and kp2 against the PD's kp
    per joint give the same gains and objective values trial for trial (np.array_equal:
    the FMU runs the same Python law in the pythonfmu host), and the same best gains."""
    fmu = exported("pd")
    bounds = 'low = 10.0\nhigh = 400.0\nscale = "log"\n'
    spec = tmp_path / "spec.toml"
    spec.write_text(f'name = "pd and its FMU"\ncontrollers = ["pd", "{fmu}"]\nbudget = 3\n'
                    f'seed = 5\nbatch = 3\nquick = true\n'
                    f'[gains.pd.kp]\n{bounds}per_joint = true\n'
                    f'[gains."{fmu}".kp1]\n{bounds}[gains."{fmu}".kp2]\n{bounds}')
    assert main(["tune", str(spec), "--out", str(tmp_path / "out"), "--quiet",
                 "--workers", "1"]) == 0
    found = json.loads((tmp_path / "out" / "tune.json").read_text())["controllers"]
    pd, ours = found["pd"], found[str(fmu)]
    assert len(pd["trials"]) == len(ours["trials"]) == 3
    asked = np.array([t["gains"]["kp"] for t in pd["trials"]])
    assert np.array_equal(asked, [[t["gains"]["kp1"], t["gains"]["kp2"]]
                                  for t in ours["trials"]])
    assert np.array_equal([t["value"] for t in pd["trials"]],
                          [t["value"] for t in ours["trials"]])
    print(f"trials kp (joint 1, joint 2): {asked.tolist()}; "
          f"ISE: {[t['value'] for t in ours['trials']]}")
    assert len(set(asked[:, 0])) == 3  # three different trials, not one repeated
    best = ours["best"]["gains"]
    assert np.array_equal(pd["best"]["gains"]["kp"], [best["kp1"], best["kp2"]])
