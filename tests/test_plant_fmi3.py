"""The plant adapter on the FMI 3.0 FMU gives the FMI 2.0 results; SCARA_COSIM_FMU names either."""

import json

import numpy as np
import pytest

from scara_cosim.app.cli import main
from scara_cosim.control.joint_space import PD
from scara_cosim.fmi.build import ENV_FMU, built_fmu
from scara_cosim.fmi.co_simulation import Plant
from scara_cosim.fmi.model_exchange import ModelExchangePlant
from scara_cosim.sim.master import simulate

VERSION_TOL = 1e-15  # same C model and instance layer behind both; measured 0
DT = 1e-3


def _run(version, **kwargs):
    with Plant(built_fmu(version)) as plant:
        assert plant.fmi_version == version
        return simulate(PD(), 2.0, DT, plant=plant, **kwargs)


def test_closed_loop_on_fmi3_equals_fmi2():
    fmi2, fmi3 = _run(2), _run(3)
    assert fmi2.status == fmi3.status == "ok"
    np.testing.assert_array_equal(fmi3.log.t, fmi2.log.t)
    np.testing.assert_allclose(fmi3.log.outputs, fmi2.log.outputs, rtol=0, atol=VERSION_TOL)
    assert np.ptp(fmi2.log.outputs[:, 0]) > 1e-2  # the arm moves


def test_divergence_on_fmi3_is_found_where_fmi2_finds_it():
    """FP = 300 from 0.5 s: both stop with the same reason. FMI 3.0 leaves a discarded step
    at its start, so its failure time is the communication point before FMI 2.0's."""
    fmi2, fmi3 = (_run(v, fp=300.0, t_perturb=0.5) for v in (2, 3))
    assert fmi2.status == fmi3.status == "diverged"
    assert fmi2.reason.startswith("fmi2DoStep failed: [DISCARD]")
    assert fmi3.reason.startswith("fmi3DoStep failed: [DISCARD]")
    assert "M(q) is not positive definite at t = 0.5" in fmi2.reason
    assert "M(q) is not positive definite at t = 0.5" in fmi3.reason
    assert fmi2.t_fail == 0.5
    assert fmi3.t_fail < fmi2.t_fail and fmi3.t_fail == pytest.approx(0.5 - DT, abs=1e-12)
    np.testing.assert_allclose(fmi3.log.outputs, fmi2.log.outputs, rtol=0, atol=VERSION_TOL)


def test_snapshots_on_fmi3_round_trip():
    with Plant(built_fmu(3)) as plant:
        plant.initialize(q0=(0.3, -0.5))
        state = plant.get_state()
        blob = plant.serialize(state)
        plant.set_values({"tau1": 2.0})
        plant.step_calls().do_step(0.0, DT)
        moved = plant.get_values(["q1", "qd1"])
        restored = plant.deserialize(blob)
        plant.set_state(restored)
        assert plant.get_values(["q1", "qd1", "tau1"]) == [0.3, 0.0, 0.0]
        plant.set_values({"tau1": 2.0})
        plant.step_calls().do_step(0.0, DT)
        assert plant.get_values(["q1", "qd1"]) == moved and moved[1] > 0
        plant.free_state(state)
        plant.free_state(restored)


def test_model_exchange_plant_on_fmi3_equals_fmi2():
    x, tau = (0.3, -0.5, 0.4, -0.2), (2.0, 0.5)
    results = []
    for version in (2, 3):
        with ModelExchangePlant(x, fmu=built_fmu(version)) as plant:
            assert plant.fmi_version == version
            results.append((plant.derivatives(0.0, x, tau), *plant.directional_jacobian(0.0, x, tau)))
    for fmi2, fmi3 in zip(*results):
        np.testing.assert_array_equal(fmi3, fmi2)
    assert np.abs(results[0][1]).max() > 0


@pytest.mark.parametrize("version", [2, 3])
def test_cli_runs_the_fmu_named_by_the_environment(version, tmp_path, monkeypatch):
    monkeypatch.setenv(ENV_FMU, str(built_fmu(version)))
    out = tmp_path / "run.json"
    assert main(["run", "--controller", "pd", "--t-end", "0.5", "--json", str(out),
                 "--quiet"]) == 0
    data = json.loads(out.read_text())
    monkeypatch.delenv(ENV_FMU)
    default = tmp_path / "default.json"
    assert main(["run", "--controller", "pd", "--t-end", "0.5", "--json", str(default),
                 "--quiet"]) == 0
    expected = json.loads(default.read_text())
    assert data["status"] == expected["status"] == "ok"
    for index in ("ise", "itse"):
        for axis in ("x", "y"):
            assert data[index][axis] == pytest.approx(expected[index][axis], rel=0, abs=1e-15)
