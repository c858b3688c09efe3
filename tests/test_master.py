"""Tests of the co-simulation master: closed-loop accuracy, CSV export, divergence handling."""

import math

import numpy as np
import pytest
from fmpy.util import read_csv

from references import plant_dynamics
from references import reference_plant as rp
from scara_cosim.control.base import Controller
from scara_cosim.control.joint_space import PD
from scara_cosim.control.registry import make_controller
from scara_cosim.fmi.co_simulation import Plant
from scara_cosim.model.parameters import nominal_parameters
from scara_cosim.model.trajectory import FlowerTrajectory
from scara_cosim.sim.master import Master, simulate

__all__ = []

DT = 1e-3


def _reference_closed_loop(t_end: float, kp=(40.0, 40.0), kv=(10.0, 10.0)):
    """The PD loop with the same ZOH, integrated segment by segment by the reference plant.

    The PD law is written again here from eq. 21 so that the test does not share the
    controller's code; the plant is the independent stiction-resolving DOP853 reference.
    """
    n = int(round(t_end / DT))
    t = np.arange(n + 1) * DT
    ref = FlowerTrajectory().joint_references(t, nominal_parameters()).rows
    plant = plant_dynamics.Plant(rp.coefficients())
    y = np.zeros(4)
    mode, events = (0, 0), []
    states = np.empty((n + 1, 4))
    states[0] = y
    for k in range(n):
        e = ref[k, 0:2] - y[0:2]
        ed = ref[k, 2:4] - y[2:4]
        tau = (kv[0] * ed[0] + kp[0] * e[0], kv[1] * ed[1] + kp[1] * e[1])
        y, mode, _ = rp._integrate_mode_segments(plant, k * DT, (k + 1) * DT, y, tau, 1.0,
                                                 mode, events)
        states[k + 1] = y
    return t, states, events


def test_pd_loop_matches_independent_integration():
    """5 s of the PD loop: FMU co-simulation vs reference, within 1e-6 rad (and rad/s*10)."""
    t_ref, states, events = _reference_closed_loop(5.0)
    res = simulate(PD(), 5.0, DT)
    assert res.status == "ok"
    np.testing.assert_array_equal(res.log.t, t_ref)
    q_err = np.abs(res.log.outputs[:, 0:2] - states[:, 0:2]).max()
    qd_err = np.abs(res.log.outputs[:, 2:4] - states[:, 2:4]).max()
    print(f"max |dq| = {q_err:.2e} rad, max |dqd| = {qd_err:.2e} rad/s, "
          f"{len(events)} friction mode changes")
    assert q_err < 1e-6
    assert qd_err < 1e-5
    # The start at rest must exercise stiction, otherwise the test would not cover it.
    assert any(e.kind == "slip" for e in events)


def test_time_grid_is_k_dt_and_log_is_complete():
    res = simulate(PD(), 0.5, DT)
    assert len(res.log) == 501
    np.testing.assert_array_equal(res.log.t, np.arange(501) * DT)
    assert np.all(np.isfinite(res.log.torque))
    np.testing.assert_allclose(res.log.ex, res.log.column("xd") - res.log.column("x"))


def test_csv_is_readable_by_fmpy(tmp_path):
    res = simulate(make_controller("smcd"), 0.2, DT)
    path = res.log.to_csv(tmp_path / "log.csv")
    traj = read_csv(path)
    assert traj.dtype.names[0] == "time"
    assert set(res.log.column_names()) == set(traj.dtype.names)
    np.testing.assert_array_equal(traj["time"], res.log.t)
    np.testing.assert_allclose(traj["ey"], res.log.ey, rtol=0, atol=0)
    np.testing.assert_allclose(traj["tau2"], res.log.torque[:, 1], rtol=0, atol=0)


def test_large_fp_diverges_and_a_sweep_continues():
    """FP = 300 is beyond the positive-definite ceiling: the FMU discards, nothing raises."""
    t_perturb = 0.5
    plant = Plant()
    try:
        results = [simulate(PD(), 1.5, DT, fp=fp, t_perturb=t_perturb, plant=plant)
                   for fp in (300.0, 1.0)]
    finally:
        plant.close()
    bad, good = results
    assert bad.status == "diverged"
    assert t_perturb <= bad.t_fail <= t_perturb + 0.2
    assert bad.reason
    assert len(bad.log) <= int(round(bad.t_fail / DT)) + 2
    assert bad.to_dict()["t_fail"] == bad.t_fail
    assert good.status == "ok" and good.t_fail is None and len(good.log) == 1501


class _NanAfter(Controller):
    """PD that returns NaN from a given time, to check the master's guard."""

    name = "nan-after"

    def __init__(self, t_bad: float) -> None:
        self._pd, self._t_bad = PD(), t_bad

    def gains(self):
        return {}

    def torque(self, t, xc, y, r):
        if t >= self._t_bad:
            return math.nan, 0.0
        return self._pd.torque(t, xc, y, r)


def test_non_finite_torque_is_never_sent():
    plant = Plant()
    try:
        res = simulate(_NanAfter(0.1), 0.3, DT, plant=plant)
        sent = plant.get_values(["tau1", "tau2"])
    finally:
        plant.close()
    assert res.status == "diverged"
    assert res.t_fail == pytest.approx(0.1, abs=DT / 2)
    assert "non-finite" in res.reason
    assert all(math.isfinite(v) for v in sent)
    assert np.all(np.isfinite(res.log.torque))
    assert res.log.t[-1] < 0.1


def test_divergence_bound_counts_as_divergence():
    res = simulate(PD(), 0.2, DT, divergence_bound=0.3)  # the start is 0.447 m off
    assert res.status == "diverged" and res.t_fail == 0.0
    assert "bound" in res.reason


def test_snapshot_restart_reproduces_a_straight_run():
    straight = simulate(make_controller("smcd"), 2.0, DT, fp=3.0, t_perturb=1.0)
    master = Master(make_controller("smcd"), 2.0, DT)
    try:
        master.start(fp=1.0, t_perturb=1.0)
        master.run_until(1.0)
        snap = master.snapshot()
        master.run_until()
        master.restore(snap, fp=3.0)
        master.run_until()
        res = master.result()
    finally:
        master.free()
    assert res.status == "ok"
    np.testing.assert_array_equal(res.log.outputs, straight.log.outputs)
    np.testing.assert_array_equal(res.log.torque, straight.log.torque)


def test_fp_300_in_experiment_2_diverges_near_130_s_and_the_sweep_goes_on():
    """The issue's case: experiment 2's perturbation at 130 s with FP = 300 (run cut at 131 s)."""
    from scara_cosim.study.experiments import ExperimentRun, run_tasks

    tasks = [ExperimentRun("pd", 131.0, fp=300.0, t_perturb=130.0),
             ExperimentRun("pd", 131.0, fp=110.0, t_perturb=130.0)]
    bad, good = run_tasks(tasks, workers=2)
    assert bad.status == "diverged"
    assert 130.0 <= bad.t_fail <= 130.1, bad.t_fail
    assert "positive definite" in bad.reason
    assert bad.metrics is not None  # what was computed before the failure is kept
    assert good.status == "ok" and good.log.t[-1] == pytest.approx(131.0)
