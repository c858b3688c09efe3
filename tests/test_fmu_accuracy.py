"""FMU trajectories against the independent stiction-resolving reference (tests/references/reference_plant.py)."""

import math

import numpy as np
import pytest
from fmpy import simulate_fmu

from support import fmu_util
from references import reference_plant as rp

# Stated tolerances (measured values in the comments, on this machine):
# Co-simulation vs reference, rad and rad/s; measured 3.7e-15 and 2.7e-16. The reference
# agrees with itself at rtol 1e-13 to the last bit here, so it supports this bound. An
# event located late, which the old bound of 1e-6 let pass, fails it: with each stick or
# slip switch taken at the end of the substep that detects it the error is 1.9e-9 rad
# (3.9e-8 rad/s), with switch times bisected only to 1e-5 s it is 1.7e-10 (3.1e-9).
CS_TOL = 1e-12
ME_TOL = 1e-7          # model exchange under CVODE at rtol 1e-10, rad; measured about 8e-9
GRID_TOL = 1e-10       # different communication grids, same held torque, rad


def _start(case):
    return {"q1": case["q0"][0], "q2": case["q0"][1],
            "qd1": case["qd0"][0], "qd2": case["qd0"][1]}


def test_cosimulation_matches_reference(fmu_files, accuracy_reference):
    t, ref = accuracy_reference
    case = rp.ACCURACY_CASE
    states = fmu_util.run_cosim(fmu_files, rp.accuracy_case_torque, t, _start(case))
    # both joints leave rest and come back to it (tests/test_reference_plant.py checks the
    # reference's events), so every switch of the FMU's event location is exercised
    np.testing.assert_allclose(states, ref, rtol=0, atol=CS_TOL)


def _zoh_input(t, torque_fn):
    """A structured input that holds torque_fn(t_k) on [t_k, t_k+1) for fmpy."""
    tau = np.array([torque_fn(tk) for tk in t])
    sig = np.zeros(2 * len(t) - 1, dtype=[("time", float), ("tau1", float), ("tau2", float)])
    sig["time"] = np.repeat(t, 2)[1:]
    sig["tau1"] = np.repeat(tau[:, 0], 2)[:-1]
    sig["tau2"] = np.repeat(tau[:, 1], 2)[:-1]
    return sig


@pytest.mark.slow
def test_model_exchange_under_cvode_matches_reference(fmu_path, accuracy_reference):
    t, ref = accuracy_reference
    case = rp.ACCURACY_CASE
    result = simulate_fmu(str(fmu_path), fmi_type="ModelExchange", start_values=_start(case),
                          input=_zoh_input(t, rp.accuracy_case_torque), stop_time=t[-1],
                          output_interval=case["dt"], relative_tolerance=1e-10,
                          output=["q1", "q2"])
    q = np.column_stack([np.interp(t, result["time"], result[n]) for n in ("q1", "q2")])
    err = np.abs(q - ref[:, :2]).max()
    assert err < ME_TOL, err


# A coasting case: moving joints under constant torque decelerate and stick inside steps.
COAST = {"q0": (0.2, 1.1), "qd0": (1.5, -2.0), "tau": (0.4, -0.6), "t_end": 0.555}


def _coast_torque(t):
    return COAST["tau"]


def _coast_start():
    return {"q1": COAST["q0"][0], "q2": COAST["q0"][1],
            "qd1": COAST["qd0"][0], "qd2": COAST["qd0"][1]}


def _grid(step):
    n = round(COAST["t_end"] / step)
    return np.arange(n + 1) * step


def _varying_grid(seed=3):
    rng = np.random.default_rng(seed)
    points = [0.0]
    while points[-1] < COAST["t_end"]:
        points.append(points[-1] + rng.uniform(0.2e-3, 4e-3))
    points[-1] = COAST["t_end"]
    # keep the common check points 0.111 k on the grid
    points = sorted(set(points) | {round(0.111 * k, 12) for k in range(6)})
    return np.array(points)


@pytest.fixture(scope="module")
def coast_reference():
    res = rp.simulate_reference_full(_coast_torque, COAST["t_end"], 1e-3, COAST["q0"],
                                     COAST["qd0"])
    kinds = {e.kind for e in res.events}
    assert "stick" in kinds, "the coasting case must stick inside a step"
    return res


@pytest.mark.parametrize("grid", [_grid(1e-3), _grid(1.5e-3), _grid(3.7e-3), _varying_grid()],
                         ids=["1ms", "1.5ms", "3.7ms", "varying"])
def test_any_communication_grid_gives_the_same_trajectory(fmu_files, coast_reference, grid):
    states = fmu_util.run_cosim(fmu_files, _coast_torque, grid, _coast_start())
    checks = [round(0.111 * k, 12) for k in range(6)]
    for tc in checks:
        i = int(np.argmin(np.abs(grid - tc)))
        j = int(np.argmin(np.abs(coast_reference.t - tc)))
        assert abs(grid[i] - tc) < 1e-12 and abs(coast_reference.t[j] - tc) < 1e-12
        np.testing.assert_allclose(states[i], coast_reference.states[j], rtol=0, atol=GRID_TOL)


def test_fp_switches_exactly_at_t_perturb(fmu_files):
    """A switch inside a communication step lands where t_perturb says, not on the grid."""
    fp, t_perturb, dt, t_end = 40.0, 0.2005, 1e-3, 0.4
    t = np.arange(round(t_end / dt) + 1) * dt
    start = {"q1": 0.3, "q2": -0.5, "FP": fp, "t_perturb": t_perturb}
    torque = rp.accuracy_case_torque
    states = fmu_util.run_cosim(fmu_files, torque, t, start)
    _, ref = rp.simulate_reference(torque, t_end, dt, (0.3, -0.5), fp=fp, t_perturb=t_perturb)
    np.testing.assert_allclose(states, ref, rtol=0, atol=1e-9)
    # the test can tell: switching one grid point later gives a visibly different run
    late = fmu_util.run_cosim(fmu_files, torque, t, dict(start, t_perturb=0.201))
    assert np.abs(late - ref).max() > 1e3 * np.abs(states - ref).max()


def _both_joints_moving(t):
    # FP scales M12 and M22 only, so it shows while joint 2 slides
    return 2.5 * math.sin(1.3 * t) + 0.5, 3.0 * math.cos(2.1 * t)


def test_fp_and_t_perturb_set_after_initialisation_act_at_t_perturb(fmu_files):
    """The default t_perturb = 0 is already past at initialisation; FP = 2 and t_perturb =
    0.7 set afterwards (both tunable) must act from 0.7, not at once."""
    fp, t_perturb, dt, t_end = 2.0, 0.7, 1e-3, 1.2
    t = np.arange(round(t_end / dt) + 1) * dt
    torque = _both_joints_moving
    fmu = fmu_util.instantiate(fmu_files, "cs", {"q1": 0.3, "q2": -0.5})
    fmu.setReal([fmu_files.vr["FP"], fmu_files.vr["t_perturb"]], [fp, t_perturb])
    states = fmu_util.run_cosim(fmu_files, torque, t, fmu=fmu)
    fmu.freeInstance()
    _, ref = rp.simulate_reference(torque, t_end, dt, (0.3, -0.5), fp=fp, t_perturb=t_perturb)
    np.testing.assert_allclose(states, ref, rtol=0, atol=1e-9)
    # the test can tell: FP acting from 0 is visibly different
    _, early = rp.simulate_reference(torque, t_end, dt, (0.3, -0.5), fp=fp, t_perturb=0.0)
    assert np.abs(early - ref).max() > 1e-4


def test_moving_t_perturb_later_unperturbs_until_then(fmu_files):
    """FP = 2 from 0.2; at 0.5 t_perturb moves to 0.8: FP is 1 on [0.5, 0.8), 2 after."""
    fp, dt, t_move, t_end = 2.0, 1e-3, 0.5, 1.2
    t = np.arange(round(t_end / dt) + 1) * dt
    k = round(t_move / dt)
    torque = _both_joints_moving
    fmu = fmu_util.instantiate(fmu_files, "cs", {"q1": 0.3, "q2": -0.5, "FP": fp,
                                                 "t_perturb": 0.2})
    first = fmu_util.run_cosim(fmu_files, torque, t[:k + 1], fmu=fmu)
    fmu.setReal([fmu_files.vr["t_perturb"]], [0.8])
    second = fmu_util.run_cosim(fmu_files, torque, t[k:], fmu=fmu)
    fmu.freeInstance()
    # the reference in two legs: FP from 0.2 up to 0.5, then from 0.8 (0.3 into the leg)
    _, leg1 = rp.simulate_reference(torque, t_move, dt, (0.3, -0.5), fp=fp, t_perturb=0.2)
    y = leg1[-1]

    def leg2(t_perturb):
        return rp.simulate_reference(lambda s: torque(s + t_move), t_end - t_move, dt, y[:2],
                                     y[2:], fp=fp, t_perturb=t_perturb)[1]
    np.testing.assert_allclose(first, leg1, rtol=0, atol=1e-9)
    np.testing.assert_allclose(second, leg2(0.8 - t_move), rtol=0, atol=1e-9)
    # the test can tell: FP kept in force from 0.5 is visibly different
    assert np.abs(leg2(0.0) - leg2(0.8 - t_move)).max() > 1e-4


def test_fmu_smooth_friction_matches_reference(fmu_files):
    """friction_eps > 0 gives fc tanh(qd/eps) friction, against the reference's smooth plant."""
    eps, dt, t_end = 0.05, 1e-3, 1.0
    t = np.arange(round(t_end / dt) + 1) * dt
    states = fmu_util.run_cosim(fmu_files, rp.accuracy_case_torque, t,
                                {"q1": 0.3, "q2": -0.5, "friction_eps": eps})
    _, ref = rp.simulate_smooth(rp.accuracy_case_torque, t_end, dt, (0.3, -0.5),
                                friction="tanh", eps=eps)
    np.testing.assert_allclose(states, ref, rtol=0, atol=1e-9)
    assert math.isfinite(states[-1, 0])
