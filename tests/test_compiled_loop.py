"""The compiled closed loop against the Python master: bit for bit, failures included."""

import json
import types

import numba
import numpy as np
import pytest

from support.custom_controller_example import (CompiledPID, JointPD, NaNAfterAQuarter,
                                               NotCompilable, ReadsPastItsParameters)
from test_sweep_engine import SPEC as ENGINE_SPEC

from scara_cosim.control.registry import CONTROLLERS, make_controller
from scara_cosim.fmi.build import built_fmu
from scara_cosim.fmi.co_simulation import Plant
from scara_cosim.sim import compiled
from scara_cosim.sim.master import Master, simulate

LAWS = tuple(CONTROLLERS)


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def plant(request):
    p = Plant(built_fmu(request.param))
    yield p
    p.close()


def assert_same_run(a, b):
    """Everything a run produces, bit for bit (np.array_equal), the loop aside."""
    assert (a.status, a.t_fail, a.reason) == (b.status, b.t_fail, b.reason)
    for field in ("t", "reference", "outputs", "torque", "errors"):
        assert np.array_equal(getattr(a.log, field), getattr(b.log, field)), field
    assert a.metrics == b.metrics


def both_loops(controller, t_end, **kwargs):
    python = simulate(controller, t_end, stepper="python", **kwargs)
    fast = simulate(controller, t_end, stepper="compiled", **kwargs)
    assert (python.stepper, fast.stepper) == ("python", "compiled")
    return python, fast


@pytest.mark.parametrize("name", LAWS)
def test_experiment_1_is_bit_identical(name, plant):
    python, fast = both_loops(make_controller(name), 130.0, plant=plant)
    assert python.ok
    assert_same_run(python, fast)


@pytest.mark.parametrize("name", LAWS)
def test_experiment_2_with_fp_is_bit_identical(name, plant):
    # at the quick length (FP from 13 s): the perturbation is what experiment 2 adds;
    # test_experiment_1_is_bit_identical runs the whole 130 s on both FMI versions
    t_end = 26.0
    python, fast = both_loops(make_controller(name), t_end, fp=2.0, t_perturb=t_end / 2,
                              plant=plant)
    assert_same_run(python, fast)


def test_a_user_law_with_a_state_is_bit_identical(plant):
    python, fast = both_loops(CompiledPID(), 20.0, fp=1.5, t_perturb=10.0, plant=plant)
    assert python.ok
    assert_same_run(python, fast)


def test_a_law_without_a_compiled_form_runs_in_python(plant):
    res = simulate(JointPD(), 1.0, plant=plant, stepper="auto")
    assert res.stepper == "python" and res.to_dict()["loop"] == "python"
    with pytest.raises(ValueError, match="'joint-pd'.*no compiled law"):
        Master(JointPD(), 1.0, plant=plant, stepper="compiled")
    with pytest.raises(ValueError, match="stepper='fast'"):
        Master(JointPD(), 1.0, plant=plant, stepper="fast")


def test_auto_compiles_long_runs(plant):
    assert simulate(make_controller("pd"), 10.0, plant=plant).stepper == "compiled"


@pytest.mark.parametrize("case", ["non-finite torque", "off the bound", "refused step"])
def test_failures_end_the_run_as_in_python(case, plant):
    kwargs = {"plant": plant}
    controller = make_controller("pd")
    if case == "non-finite torque":
        controller = NaNAfterAQuarter()
    elif case == "off the bound":
        kwargs["divergence_bound"] = 2e-3
    else:  # M stops being positive definite when FP = 300 acts: the FMU discards the step
        kwargs.update(fp=300.0, t_perturb=0.5)
    python, fast = both_loops(controller, 2.0, **kwargs)
    assert python.status == "diverged" and python.t_fail is not None
    assert {"non-finite torque": "non-finite controller torque (nan, 0.0)",
            "off the bound": "tracking error above the bound",
            "refused step": "not positive definite"}[case] in python.reason
    assert_same_run(python, fast)


def _loop_with_one_ulp_in_the_state(version):
    """The compiled loop with its state update moved by one ulp: a planted defect."""
    def advance(xc, dxc, dt):
        for i in range(xc.shape[0]):
            xc[i] = np.nextafter(xc[i] + dt * dxc[i], np.inf)

    source = compiled._LOOP_SOURCES[version]
    planted = types.FunctionType(source.__code__, {**source.__globals__,
                                                   "_advance_state": numba.njit(advance)})
    return planted


def test_the_equality_sees_a_planted_one_ulp_change(plant, monkeypatch):
    version = plant.fmi_version
    honest = compiled._loop_for(plant.compiled_binding().functions)
    planted = numba.njit(honest.signatures[0])(_loop_with_one_ulp_in_the_state(version))
    monkeypatch.setitem(compiled._loops, version, planted)
    python, fast = both_loops(make_controller("smcd"), 2.0, plant=plant)
    with pytest.raises(AssertionError):
        assert_same_run(python, fast)


# the engine tests' sweep (noise, saturation, an uncertain plant, a dt grid) on every law
SWEEP = ENGINE_SPEC.replace('controllers = ["pd", "id"]', f"controllers = {json.dumps(LAWS)}")


def test_a_sweep_with_noise_saturation_and_an_uncertain_plant_is_bit_identical(plant):
    from scara_cosim.engine.worker import WorkerContext
    from scara_cosim.sweep.execute import SweepSetup, run_point
    from scara_cosim.sweep.plan import plan_runs
    from scara_cosim.sweep.spec import parse_spec

    spec = parse_spec(SWEEP)
    assert spec.controllers == LAWS
    context = WorkerContext(built_fmu(plant.fmi_version))
    rows = {}
    try:
        for loop in ("python", "compiled"):
            setup = SweepSetup.from_spec(spec, loop)
            rows[loop] = [run_point(setup, p, context) for p in plan_runs(spec)]
    finally:
        context.close()
    assert {r["loop"] for r in rows["compiled"]} == {"compiled"}
    assert {r["status"] for r in rows["python"]} >= {"ok"}
    for a, b in zip(rows["python"], rows["compiled"]):
        for key in a:
            if key not in ("wall_time", "loop"):
                assert a[key] == b[key] or (a[key] != a[key] and b[key] != b[key]), key


@pytest.mark.parametrize("name", LAWS)
def test_the_fp_search_finds_the_same_tolerated_fp(name, plant):
    from scara_cosim.study.experiments import experiment
    from scara_cosim.study.robustness import search_fp

    if plant.fmi_version == 3 and name not in ("pd", "smcd"):
        pytest.skip("FMI 3.0: two laws suffice, the loop is the same code")
    exp = experiment(2, quick=True)
    fmu = built_fmu(plant.fmi_version)
    found = {loop: search_fp(name, t_end=exp.t_end, t_perturb=exp.t_perturb, fmu=fmu,
                             stepper=loop) for loop in ("python", "compiled")}
    python, fast = found["python"], found["compiled"]
    assert (python.stepper, fast.stepper) == ("python", "compiled")
    assert (python.fp_tolerated, python.fp_failed) == (fast.fp_tolerated, fast.fp_failed)
    assert python.evaluations == fast.evaluations


@pytest.mark.parametrize("name", ["pd", "pdg", "id", "smcd"])
def test_a_forensic_run_and_fp_scan_are_bit_identical(name, plant):
    from scara_cosim.analysis.forensics.runs import ForensicRun, run_indexes
    from scara_cosim.analysis.forensics.thresholds import FpScan, scan_fp

    config = ForensicRun(name, plant=(("fc1", 0.0),), t_end=13.0, rule="rectangle",
                       fmu=str(built_fmu(plant.fmi_version)))
    runs = {s: run_indexes(config, plant=plant, stepper=s) for s in ("python", "compiled")}
    assert runs["python"].status == "ok"
    assert runs["python"].values == runs["compiled"].values
    task = FpScan("t", config, (1.0, 4.0, 40.0), t_perturb=2.0, t_end=4.0)
    scans = {s: scan_fp(task, plant=plant, stepper=s) for s in ("python", "compiled")}
    for a, b in zip(scans["python"], scans["compiled"]):
        assert (a.fp, a.status, a.t_fail) == (b.fp, b.status, b.t_fail)
        assert np.array_equal(a.bins, b.bins)


def test_a_law_numba_cannot_compile_runs_in_python_under_auto(plant):
    with pytest.warns(RuntimeWarning, match="numba cannot compile the law .*_uses_decimal"):
        res = simulate(NotCompilable(), 10.0, plant=plant, stepper="auto")
    assert res.stepper == "python" and res.ok
    with pytest.raises(compiled.LawCompileError, match="_uses_decimal"):
        Master(NotCompilable(), 1.0, plant=plant, stepper="compiled")


def test_a_law_reading_past_its_parameters_ends_its_run_as_error_in_both_loops(plant):
    runs = {loop: simulate(ReadsPastItsParameters(), 0.1, plant=plant, stepper=loop)
            for loop in ("python", "compiled")}
    for res in runs.values():
        assert (res.status, res.t_fail, len(res.log.t)) == ("error", 0.0, 0)
        assert res.reason.startswith("the controller raised IndexError"), res.reason


def test_run_exits_2_on_a_law_numba_cannot_compile(capsys, monkeypatch):
    from scara_cosim.app.cli import main

    with pytest.raises(SystemExit) as info:
        main(["run", "--controller", "support.custom_controller_example:NotCompilable",
              "--t-end", "1", "--stepper", "compiled", "--quiet"])
    assert info.value.code == 2
    assert "numba cannot compile the law" in capsys.readouterr().err


def test_an_edit_of_what_the_laws_call_clears_numba_s_cache(tmp_path):
    """numba keys a cache on the function's own file: the stamp covers the rest."""
    folder = tmp_path / "__pycache__"
    folder.mkdir()
    source = tmp_path / "helpers.py"
    source.write_text("x = 1\n")
    cached = folder / "laws.pd_law-32.py311.nbi"
    cached.write_text("")
    stamp = tmp_path / "stamp"
    assert compiled.clear_stale_cache((str(source),), stamp) and not cached.exists()
    cached.write_text("")
    assert not compiled.clear_stale_cache((str(source),), stamp) and cached.exists()
    source.write_text("x = 2\n")
    assert compiled.clear_stale_cache((str(source),), stamp) and not cached.exists()


def test_the_c_importer_replaying_the_torques_retraces_the_compiled_run():
    """The second importer (tests/support/fmi_harness.c), fed the run's torques, lands on every
    logged state bit for bit: the compiled loop drives the FMU as any importer would."""
    from support.fmi_harness import run_harness

    fmu = built_fmu(2)
    plant = Plant(fmu)
    try:
        res = simulate(make_controller("smcd"), 3.0, plant=plant, stepper="compiled")
    finally:
        plant.close()
    states = run_harness(fmu, 3.0, 1e-3, (0.0, 0.0), torques=res.log.torque[:-1])
    assert np.array_equal(states[:, 1:], res.log.outputs[:, :4])
