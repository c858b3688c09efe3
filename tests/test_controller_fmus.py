"""Controller FMUs in every study path: a PD built in C equals the built-in PD; refusals and failures, word for word."""

import json
import shutil
import re
from pathlib import Path

import numpy as np
import pytest

from scara_cosim.app.cli import main
from scara_cosim.control import make_controller
from scara_cosim.control.laws import pd_law
from scara_cosim.engine import Engine
from scara_cosim.model.controller_interface import CONTROLLER_INPUT_NAMES, CONTROLLER_OUTPUT_NAMES
from scara_cosim.sim import FmuController, simulate
from scara_cosim.sim.fmu_controller import controller_for_run
from scara_cosim.study import ToleranceCriterion, experiment, run_experiment, search_all
from scara_cosim.study.experiments import located_controller, ship_controller_fmus
from scara_cosim.sweep import parse_spec, read_runs, run_sweep
from scara_cosim.sweep.measurement import MeasuredController
from support.controller_fmus import edited_description

QUICK2 = experiment(2, quick=True)
INTERFACE = "(docs/controller-fmus.md)"


@pytest.fixture(scope="module")
def engine():
    """A LocalCluster of 2 workers for the module's batches."""
    with Engine(2) as running:
        yield running


def _same_indexes(a, b):
    """ISE and ITSE of two run results, bit for bit."""
    assert a.status == b.status == "ok"
    assert a.to_dict()["ise"] == b.to_dict()["ise"]
    assert a.to_dict()["itse"] == b.to_dict()["itse"]


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_a_pd_fmu_runs_as_the_built_in_pd_bit_for_bit(controller_fmus, fmi_version):
    fmu = controller_fmus("feedthrough", fmi_version)
    ours, theirs = simulate(FmuController(fmu), 13.0), simulate(make_controller("pd"), 13.0)
    assert np.array_equal(ours.log.outputs, theirs.log.outputs)
    assert np.array_equal(ours.log.torque, theirs.log.torque)
    _same_indexes(ours, theirs)
    assert (ours.coupling, ours.stepper) == ("direct", "compiled")  # auto: numba is loaded


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_without_feedthrough_it_is_the_loop_with_a_one_step_delay(controller_fmus, fmi_version):
    fmu = controller_fmus("delayed", fmi_version)
    ours = simulate(FmuController(fmu), 13.0)
    delayed = simulate(make_controller("pd"), 13.0, coupling="delayed")
    assert ours.coupling == delayed.coupling == "one-step delay"
    assert np.array_equal(ours.log.outputs, delayed.log.outputs)
    assert np.array_equal(ours.log.torque, delayed.log.torque)
    # the delay measured: the torque on step k+1 is the law of the samples at step k
    log, p = ours.log, make_controller("pd").law_parameters()
    law = [pd_law(0.0, (), y, r, p, []) for y, r in zip(log.outputs.tolist(), log.reference)]
    assert np.array_equal(log.torque[1:-1], np.array(law[:-2]))
    assert np.array_equal(log.torque[0], [0.0, 0.0])
    assert not np.array_equal(ours.log.outputs, simulate(make_controller("pd"), 13.0).log.outputs)


def test_the_cli_runs_it_with_its_gains_and_says_the_coupling(controller_fmus, tmp_path, capsys):
    fmu = str(controller_fmus("delayed"))
    assert main(["run", "--controller", fmu, "--t-end", "2", "--gain", "kp1=60", "--quiet",
                 "--json", str(tmp_path / "run.json")]) == 0
    data = json.loads((tmp_path / "run.json").read_text())
    assert (data["controller"], data["coupling"]) == (fmu, "one-step delay")
    assert capsys.readouterr().out.splitlines()[0] == f"{fmu}: ok; coupling: one-step delay"
    assert main(["run", "--controller", "pd", "--t-end", "2", "--gain", "kp=60,40", "--quiet",
                 "--coupling", "delayed", "--json", str(tmp_path / "pd.json")]) == 0
    assert json.loads((tmp_path / "pd.json").read_text())["ise"] == data["ise"]
    assert main(["run", "--controller", fmu, "--t-end", "2", "--gain", "kp1=60", "--quiet",
                 "--stepper", "compiled", "--json", str(tmp_path / "compiled.json")]) == 0
    compiled = json.loads((tmp_path / "compiled.json").read_text())
    assert (compiled["loop"], compiled["ise"]) == ("compiled", data["ise"])


def test_experiments_and_fp_search_on_two_workers_equal_the_built_in_pd(controller_fmus, engine):
    fmus = [str(controller_fmus("feedthrough", v)) for v in (2, 3)]
    keys = ["pd", *fmus]
    for number in (1, 2):
        runs = run_experiment(number, keys, quick=True, engine=engine,
                              fp=dict.fromkeys(keys, 110.0))
        for fmu in fmus:
            _same_indexes(runs[fmu], runs["pd"])
    nostate = str(controller_fmus("nostate"))
    searches = search_all(["pd", fmus[0], nostate], engine=engine, t_perturb=QUICK2.t_perturb,
                          t_end=QUICK2.t_end, criterion=ToleranceCriterion())
    for key in (fmus[0], nostate):
        assert searches[key].fp_tolerated == searches["pd"].fp_tolerated
        assert searches[key].fp_failed == searches["pd"].fp_failed
    assert searches[fmus[0]].note == "" and searches[fmus[0]].steps_saved > 0
    assert searches[nostate].steps_saved == 0
    assert searches[nostate].note == (
        f"controller FMU {nostate} cannot get and set its state (canGetAndSetFMUstate is "
        "false): every candidate FP was simulated from t = 0")


def test_a_two_worker_sweep_ships_it_and_goes_on_past_its_failures(controller_fmus, engine,
                                                                    tmp_path):
    fmu, broken = str(controller_fmus("feedthrough")), str(controller_fmus("noinstance"))
    spec = parse_spec(f"""
name = "controller FMU"
controllers = ["pd", "{fmu}", "{broken}"]
samples = 3
seed = 1
t_end = 2.0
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
    run_sweep(spec, tmp_path / "sweep", engine=engine, quiet=True, outputs=False)
    rows = read_runs(tmp_path / "sweep").set_index(["controller", "sample"])
    index = ["ise_x", "ise_y", "itse_x", "itse_y", "max_error", "status"]
    assert rows.loc["pd", index].equals(rows.loc[fmu, index])
    failed = rows.loc[broken]
    assert set(failed["status"]) == {"error"}
    # named as the spec names it, though the worker ran its own copy
    assert failed["reason"].iloc[0] == (
        f"the controller FMU {broken} could not be instantiated: Failed to instantiate model "
        "([ERROR] logStatusError: fmi2Instantiate: this variant (noinstance) never "
        "instantiates)")


def test_reproduce_quick_takes_it_beside_the_pd(foreign_reproduction):
    """The run shared with tests/test_custom_controller.py, which has an own law besides."""
    run = foreign_reproduction
    fmu, delayed, out = run.fmu, run.delayed, run.out
    table1 = json.loads((out / "table1.json").read_text())
    assert table1[fmu]["ise"] == table1["pd"]["ise"]
    assert table1[fmu]["itse"] == table1["pd"]["itse"]
    searches = json.loads((out / "robustness.json").read_text())
    assert searches[fmu]["fp_tolerated"] == searches["pd"]["fp_tolerated"]
    poles = json.loads((out / "poles.json").read_text())
    # both analysed from the outside; the PD FMU's sampled dt limit is the PD's
    assert poles["not_analysed"] == {} and {fmu, str(delayed)} <= set(poles["nominal"])
    sampled = json.loads((out / "sampled.json").read_text())
    assert sampled["nominal"][fmu]["dt_limit"] == sampled["nominal"]["pd"]["dt_limit"]
    report = (out / "report.md").read_text()
    label = f"PDController, controller FMU {delayed.name} (not the paper's)"
    assert f"| {label} | ISE |" in report
    assert (f"except {label}: one-step delay (a controller FMU without direct feedthrough"
            in report.replace("\n", " "))
    assert table1[str(delayed)]["coupling"] == "one-step delay"


def _copy_on_worker(name, handles):
    """Where a worker has the controller FMU ``name``, and that file's bytes."""
    path = located_controller(handles, name)
    return path, Path(path).read_bytes()


def test_the_engine_sends_the_workers_their_own_copy(controller_fmus, engine):
    fmu = str(controller_fmus("feedthrough"))
    handles = ship_controller_fmus(engine, ["pd", fmu, fmu])
    assert list(handles) == [fmu]
    (path, data), = engine.map(_copy_on_worker, [fmu], handles)
    assert path != fmu and data == Path(fmu).read_bytes()


def _accepted(names):
    return str(list(names))


REFUSALS = {
    "an input outside the interface": (
        lambda t: t.replace('name="q1d"', 'name="foo"'),
        "input 'foo' is not one of the interface's inputs " + _accepted(CONTROLLER_INPUT_NAMES)
        + "; no map entry names it (--map foo=q1, say)"),
    "a missing torque": (
        lambda t: t.replace('name="tau2"', 'name="tau_2"'),
        "it has no output 'tau2'; a controller FMU must declare the outputs "
        + _accepted(CONTROLLER_OUTPUT_NAMES) + ", or a map entry names the output each comes "
        "from (its outputs are ['tau1', 'tau_2']: --map tau2=NAME)"),
    "a torque of another causality": (
        lambda t: t.replace('name="tau1" valueReference="9" causality="output"',
                            'name="tau1" valueReference="9" causality="local"'),
        "variable 'tau1' has causality 'local'; the controller's torques "
        + _accepted(CONTROLLER_OUTPUT_NAMES) + " must be outputs"),
    "a torque of another variability": (
        lambda t: t.replace('causality="output" variability="continuous" initial="calculated" '
                            'description="Torque at joint 1"',
                            'causality="output" variability="fixed" initial="calculated" '
                            'description="Torque at joint 1"'),
        "output 'tau1' has variability 'fixed'; an output of the interface is continuous or "
        "discrete"),
    "an input of another type": (
        lambda t: t.replace('description="Measured angle of joint 1">\n      <Real start="0.0"/>',
                            'description="Measured angle of joint 1">\n      '
                            '<Integer start="0"/>'),
        "input 'q1' is of type Integer, not a real"),
    "another FMI version": (
        lambda t: t.replace('fmiVersion="2.0"', 'fmiVersion="1.0"'),
        "FMI 1.0 is not supported; a controller FMU is FMI 2.0 or 3.0"),
    "model exchange only": (
        lambda t: t.replace("<CoSimulation modelIdentifier", "<ModelExchange modelIdentifier")
        .replace(' canHandleVariableCommunicationStepSize="true"', ""),
        "it is not a co-simulation FMU (its model description has no CoSimulation element)"),
}


@pytest.mark.parametrize("case", list(REFUSALS))
def test_a_description_off_the_interface_is_refused_before_any_run(controller_fmus, tmp_path,
                                                                    case, capsys):
    edit, reason = REFUSALS[case]
    fmu = edited_description(controller_fmus("feedthrough"), tmp_path, edit)
    expected = f"controller FMU {fmu.resolve()}: {reason} {INTERFACE}"
    with pytest.raises(ValueError) as raised:
        controller_for_run(str(fmu))
    assert str(raised.value) == expected
    for argv in (["run", "--controller", str(fmu)],
                 ["experiment", "1", "--controllers", f"pd,{fmu}", "--out", str(tmp_path)]):
        with pytest.raises(SystemExit) as stop:
            main(argv)
        assert stop.value.code == 2
        assert capsys.readouterr().err.rstrip().endswith(f"error: {expected}")


def test_a_gain_it_does_not_have_and_a_direct_coupling_it_cannot_give_are_refused(
        controller_fmus):
    fmu = controller_fmus("feedthrough")
    with pytest.raises(ValueError) as raised:
        controller_for_run(str(fmu), {"kp": 3.0})
    assert str(raised.value) == (
        f"controller FMU {fmu}: no parameter 'kp'; its parameters are "
        "['fail_at', 'kp1', 'kp2', 'kv1', 'kv2', 'nan_at']")
    with pytest.raises(ValueError) as raised:
        simulate(FmuController(controller_fmus("delayed")), 1.0, coupling="direct")
    assert str(raised.value) == (
        f"coupling='direct': controller FMU {str(controller_fmus('delayed'))!r} has no direct "
        "feedthrough (one-step delay); its torques lag a step")


def test_a_replaced_spec_checks_its_gains_without_opening_the_fmu_again(controller_fmus,
                                                                        monkeypatch):
    """A frozen spec reads its FMU once, where it is made; dataclasses.replace and
    with_gains check new gains against that description (counted: the opens)."""
    import dataclasses

    import scara_cosim.sim.fmu_controller as fmu_controller
    from scara_cosim.study import ControllerSpec

    fmu = str(controller_fmus("feedthrough"))
    opens = []
    read = fmu_controller.describe_controller_fmu
    monkeypatch.setattr(fmu_controller, "describe_controller_fmu",
                        lambda path, *more: opens.append(path) or read(path, *more))
    spec = ControllerSpec("mine", fmu)
    assert len(opens) == 1 and spec.label.startswith(f"{spec.description.model_name}, ")
    faster = dataclasses.replace(spec, gains=(("kp1", 60.0),))
    slower = faster.with_gains(kp2=20.0)
    assert len(opens) == 1
    assert (faster.label, slower.gains) == (spec.label, (("kp1", 60.0), ("kp2", 20.0)))
    with pytest.raises(ValueError, match="no parameter 'kp'"):
        dataclasses.replace(spec, gains=(("kp", 3.0),))  # still checked, still not opened
    assert len(opens) == 1
    assert slower.build().parameter_values() == {"kp1": 60.0, "kp2": 20.0}  # a run opens it
    assert len(opens) == 2


@pytest.mark.parametrize("variant, fmi_version", [("feedthrough", 2), ("feedthrough", 3),
                                                  ("delayed", 2), ("delayed", 3)])
@pytest.mark.parametrize("gains", [{}, {"fail_at": 0.5}, {"nan_at": 0.5}], ids=str)
def test_the_compiled_loop_gives_the_python_loops_numbers(controller_fmus, variant,
                                                          fmi_version, gains):
    noise = np.random.default_rng(7).normal(0.0, 1e-3, (2001, 4))
    plain = FmuController(controller_fmus(variant, fmi_version), gains)
    measured = MeasuredController(plain, 1e-3, noise, (15.0, 8.0))
    for controller, coupling in ((plain, None), (measured, None), (plain, "delayed")):
        runs = [simulate(controller, 2.0, stepper=loop, coupling=coupling)
                for loop in ("compiled", "python")]
        assert [r.stepper for r in runs] == ["compiled", "python"]
        compiled, python = runs
        assert np.array_equal(compiled.log.outputs, python.log.outputs)
        assert np.array_equal(compiled.log.torque, python.log.torque)
        assert (compiled.status, compiled.t_fail, compiled.reason, compiled.coupling) == (
            python.status, python.t_fail, python.reason, python.coupling)


def test_one_without_inputs_runs_in_the_compiled_loop_as_in_the_python_loop(controller_fmus,
                                                                           tmp_path):
    # every input made a local: the FMU's law sees its start values, 0, so no torque
    fmu = edited_description(controller_fmus("delayed"), tmp_path, lambda t: t.replace(
        'causality="input" variability="continuous"',
        'causality="local" variability="continuous" initial="exact"'))
    controller = FmuController(fmu, {"kp1": 60.0})
    assert controller.description.inputs == ()
    compiled, python = (simulate(controller, 0.5, stepper=loop) for loop in ("compiled", "python"))
    # the compiled loop sent nValues = 1 with no value reference: an over-read, and the
    # FMU refused the garbage reference (or would have set whatever it named)
    assert (compiled.status, compiled.reason) == ("ok", "")
    assert not compiled.log.torque.any()
    assert np.array_equal(compiled.log.outputs, python.log.outputs)


def test_the_compiled_loop_names_a_bound_crossing_as_the_python_loop(controller_fmus):
    fmu = FmuController(controller_fmus("feedthrough"))
    runs = [simulate(fmu, 2.0, stepper=loop, divergence_bound=0.3) for loop in ("compiled", "python")]
    assert [(r.status, r.t_fail, r.reason) for r in runs] == [
        ("diverged", 0.0, "tracking error above the bound 0.3 m")] * 2


FAILURES = {
    # (gains, status, t_fail, samples logged, reason): the failed doStep's sample is logged
    "an error status": ({"fail_at": 0.5}, "error", 0.5, 501,
                        "the controller FMU's fmi2DoStep failed: [ERROR] logStatusError: "
                        "doStep failed at t=0.5 (fail_at=0.5)"),
    "a non-finite torque": ({"nan_at": 0.5}, "diverged", 0.5, 500,
                            "non-finite controller torque (nan, nan); not sent to the FMU"),
}


@pytest.mark.parametrize("case", list(FAILURES))
def test_a_failing_controller_fmu_ends_its_run_with_the_reason(controller_fmus, case):
    gains, status, t_fail, logged, reason = FAILURES[case]
    res = simulate(FmuController(controller_fmus("feedthrough"), gains), 2.0)
    assert (res.status, res.t_fail, res.reason, len(res.log)) == (status, t_fail, reason, logged)


@pytest.mark.parametrize("loop", ["python", "compiled"])
def test_an_fmi2_log_message_is_formatted_with_its_arguments(controller_fmus, loop):
    # the variant logs logger(env, name, fmi2Error, "logStatusError", "%s", text)
    fmu = FmuController(controller_fmus("logformat", 2), {"fail_at": 0.5})
    res = simulate(fmu, 2.0, stepper=loop)
    assert (res.status, res.t_fail, res.reason) == (
        "error", 0.5, "the controller FMU's fmi2DoStep failed: [ERROR] logStatusError: "
                      "doStep failed at t=0.5 (fail_at=0.5)")


def test_one_that_does_not_instantiate_ends_only_its_own_run(controller_fmus):
    broken = str(controller_fmus("noinstance"))
    runs = run_experiment(1, ["pd", broken], quick=True, workers=1)
    assert runs["pd"].status == "ok"
    res = runs[broken]
    assert (res.status, res.t_fail, len(res.log)) == ("error", 0.0, 0)
    assert res.reason == (
        f"the controller FMU {broken} could not be "
        "instantiated: Failed to instantiate model ([ERROR] logStatusError: fmi2Instantiate: "
        "this variant (noinstance) never instantiates)")


def test_one_that_crashes_its_worker_is_a_lost_run_and_the_rest_go_on(controller_fmus, engine):
    crash = str(controller_fmus("crash"))
    runs = run_experiment(1, ["pd", crash], quick=True, engine=engine)
    assert runs["pd"].status == "ok"
    assert (runs[crash].status, runs[crash].t_fail, len(runs[crash].log)) == ("error", 0.0, 0)
    assert re.fullmatch(r"the worker process running it died \d+ times \(the controller or the "
                        r"plant ended the process; nothing of the run was kept\)",
                        runs[crash].reason), runs[crash].reason


def test_its_parameters_are_gains_on_the_command_line_and_in_a_sweep_spec(controller_fmus,
                                                                           tmp_path):
    fmu = str(controller_fmus("feedthrough"))
    assert main(["experiment", "1", "--quick", "--workers", "1", "--quiet", "--controllers",
                 f"pd,{fmu}", "--gain", "pd:kp=60,40", "--gain", f"{fmu}:kp1=60",
                 "--out", str(tmp_path / "x")]) == 0
    table1 = json.loads((tmp_path / "x" / "table1.json").read_text())
    assert table1[fmu]["ise"] == table1["pd"]["ise"]
    unchanged = simulate(make_controller("pd"), experiment(1, quick=True).t_end)
    assert table1[fmu]["ise"] != unchanged.to_dict()["ise"]  # the gain took effect
    spec = parse_spec(f"""
name = "gains"
controllers = ["pd", "{fmu}"]
samples = 2
seed = 1
t_end = 1.0
[uncertain.fc1]
distribution = "uniform"
low = 0.9
high = 1.1
[gains.pd]
kp = [60.0, 40.0]
[gains."{fmu}"]
kp1 = 60.0
""")
    run_sweep(spec, tmp_path / "sweep", workers=1, quiet=True, outputs=False)
    rows = read_runs(tmp_path / "sweep").set_index(["controller", "sample"])
    assert rows.loc["pd", ["ise_x", "ise_y"]].equals(rows.loc[fmu, ["ise_x", "ise_y"]])


def test_a_worker_builds_a_swept_gain_on_its_own_copy_alone(controller_fmus, tmp_path, fmu_path):
    """A worker on another machine has its copy, not the path the client was given."""
    from scara_cosim.engine import WorkerContext
    from scara_cosim.study import as_spec
    from scara_cosim.sweep.execute import law

    given, copy = tmp_path / "given.fmu", tmp_path / "copy.fmu"
    shutil.copy(controller_fmus("feedthrough"), given)
    shutil.copy(given, copy)
    spec = as_spec(str(given))
    given.unlink()
    controller = law(WorkerContext(fmu_path), spec, (("kp1", 60.0),), located=str(copy))
    assert (controller.name, controller.path) == (str(given), str(copy))
    assert controller.parameter_values() == {"kp1": 60.0}
