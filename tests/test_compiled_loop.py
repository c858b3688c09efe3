"""The compiled closed loop against the Python master: bit for bit, failures included."""

import types

import numba
import numpy as np
import pytest

from custom_controller_example import CompiledPID, JointPD, NaNAfterAQuarter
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
    python = simulate(controller, t_end, loop="python", **kwargs)
    fast = simulate(controller, t_end, loop="compiled", **kwargs)
    assert (python.loop, fast.loop) == ("python", "compiled")
    return python, fast


@pytest.mark.parametrize("name", LAWS)
def test_experiment_1_is_bit_identical(name, plant):
    python, fast = both_loops(make_controller(name), 130.0, plant=plant)
    assert python.ok
    assert_same_run(python, fast)


@pytest.mark.parametrize("name", LAWS)
def test_experiment_2_with_fp_is_bit_identical(name, plant):
    # whole on FMI 2.0, at the quick length on 3.0 (the loop is the same code for both)
    t_end = 260.0 if plant.fmi_version == 2 else 26.0
    python, fast = both_loops(make_controller(name), t_end, fp=2.0, t_perturb=t_end / 2,
                              plant=plant)
    assert_same_run(python, fast)


def test_a_user_law_with_a_state_is_bit_identical(plant):
    python, fast = both_loops(CompiledPID(), 20.0, fp=1.5, t_perturb=10.0, plant=plant)
    assert python.ok
    assert_same_run(python, fast)


def test_a_law_without_a_compiled_form_runs_in_python(plant):
    res = simulate(JointPD(), 1.0, plant=plant, loop="auto")
    assert res.loop == "python" and res.to_dict()["loop"] == "python"
    with pytest.raises(ValueError, match="'joint-pd'.*no compiled law"):
        Master(JointPD(), 1.0, plant=plant, loop="compiled")
    with pytest.raises(ValueError, match="loop='fast'"):
        Master(JointPD(), 1.0, plant=plant, loop="fast")


def test_auto_compiles_long_runs(plant):
    assert simulate(make_controller("pd"), 10.0, plant=plant).loop == "compiled"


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
