"""Checks that the independent reference plant (tests/references/reference_plant.py) is itself right."""

import math
import subprocess
import time

import numpy as np
import pytest
from scipy.linalg import expm

from references import reference_plant as rp
from support.fmi_harness import compile_harness

LINEAR = {"fc1": 0.0, "fc2": 0.0, "C11_s2": 0.0, "C12_s2": 0.0, "C21_s2": 0.0,
          "M11_c2": 0.0, "M12_c2": 0.0}


def _linear_zoh_maps(c, fp, h):
    """Return (Ad, Bd) of M qdd + D qd = tau held over h, by the augmented expm."""
    m = np.array([[c["M11_0"], c["M12_0"] * fp], [c["M12_0"] * fp, c["M22_0"] * fp]])
    minv = np.linalg.inv(m)
    a = np.zeros((6, 6))
    a[0:2, 2:4] = np.eye(2)
    a[2:4, 2:4] = -minv @ np.diag([c["C11_0"], c["C22_0"]])
    a[2:4, 4:6] = minv
    e = expm(a * h)
    return e[:4, :4], e[:4, 4:6]


def _linear_torque(t):
    return 2.0 * math.sin(3.0 * t), 1.5 * math.cos(2.0 * t) - 0.4


def test_linear_case_matches_matrix_exponential():
    # Velocities start nonzero and cross zero, so the (frictionless) stop and reverse
    # events run too, and the FP switch falls inside a step.
    dt, t_end, fp, t_perturb = 1e-3, 1.0, 3.0, 0.4567
    q0, qd0 = (0.3, -0.5), (0.8, -0.6)
    res = rp.simulate_reference_full(_linear_torque, t_end, dt, q0, qd0, params=LINEAR,
                                     fp=fp, t_perturb=t_perturb)
    c = rp.coefficients(LINEAR)
    full = {f: _linear_zoh_maps(c, f, dt) for f in (1.0, fp)}
    x = np.array([*q0, *qd0])
    expected = [x]
    for k in range(len(res.t) - 1):
        t0, t1 = k * dt, (k + 1) * dt
        u = np.array(_linear_torque(t0))
        if t0 < t_perturb < t1:
            for f, h in ((1.0, t_perturb - t0), (fp, t1 - t_perturb)):
                ad, bd = _linear_zoh_maps(c, f, h)
                x = ad @ x + bd @ u
        else:
            ad, bd = full[fp if t0 >= t_perturb else 1.0]
            x = ad @ x + bd @ u
        expected.append(x)
    expected = np.array(expected)
    assert res.count("reverse") >= 2
    np.testing.assert_allclose(res.states, expected, rtol=0, atol=1e-9)


def test_smooth_helper_matches_matrix_exponential():
    dt, t_end = 1e-3, 0.5
    t, s = rp.simulate_smooth(_linear_torque, t_end, dt, (0.1, 0.2), params=LINEAR)
    ad, bd = _linear_zoh_maps(rp.coefficients(LINEAR), 1.0, dt)
    x = np.array([0.1, 0.2, 0.0, 0.0])
    for k in range(len(t) - 1):
        x = ad @ x + bd @ np.array(_linear_torque(k * dt))
    np.testing.assert_allclose(s[-1], x, rtol=0, atol=1e-9)


def test_stiction_holds_both_joints_exactly():
    c = rp.coefficients()

    def torque(t):
        return 0.99 * c["fc1"] * math.sin(5.0 * t), -0.99 * c["fc2"] * math.cos(3.0 * t)

    q0 = (0.3, -0.5)
    res = rp.simulate_reference_full(torque, 0.5, 1e-3, q0)
    assert np.array_equal(res.states, np.tile([*q0, 0.0, 0.0], (len(res.t), 1)))
    assert not res.events
    assert not res.modes.any()


def _decoupled_pose(c):
    """Return q2 where M12 = 0, so joint 1 sliding and joint 2 stuck separate by hand."""
    return math.acos(-c["M12_0"] / c["M12_c2"])


def test_single_joint_breakaway_closed_form():
    # At M12 = 0 with joint 2 stuck: M11 qdd1 + C11_0 qd1 = tau1 - fc1, and joint 2's
    # holding torque is tau2 - C21_s2 s2 qd1^2, which reaches -fc2 at a known time.
    c = rp.coefficients()
    q2 = _decoupled_pose(c)
    tau1, delta = 10.0, 4e-3
    tau2 = -c["fc2"] + delta
    m11 = c["M11_0"] + c["M11_c2"] * math.cos(q2)
    tc = m11 / c["C11_0"]
    v_inf = (tau1 - c["fc1"]) / c["C11_0"]
    v_star = math.sqrt(delta / (c["C21_s2"] * math.sin(q2)))
    t_star = -tc * math.log(1.0 - v_star / v_inf)
    dt = 1e-3
    res = rp.simulate_reference_full(lambda t: (tau1, tau2), 0.1, dt, (0.2, q2))

    slips = [e for e in res.events if e.kind == "slip"]
    assert [(e.joint, e.t) for e in slips[:1]] == [(0, 0.0)]
    assert len(slips) == 2 and slips[1].joint == 1
    assert slips[1].t == pytest.approx(t_star, abs=1e-9)

    before = res.t <= t_star
    t = res.t[before]
    np.testing.assert_allclose(res.states[before, 2], v_inf * (1.0 - np.exp(-t / tc)),
                               rtol=0, atol=1e-11)
    np.testing.assert_allclose(res.states[before, 0], 0.2 + v_inf * (t - tc * (1.0 - np.exp(-t / tc))),
                               rtol=0, atol=1e-11)
    # Stuck means exactly stuck, not nearly.
    assert np.all(res.states[before, 3] == 0.0) and np.all(res.states[before, 1] == q2)
    assert np.all(res.states[~before, 3] < 0.0)


def _check_mode_consistency(res, torque_fn, fp=1.0, t_perturb=math.inf):
    """Assert that every stuck joint is exactly at rest within +-fc, and sliders move right."""
    c = rp.coefficients()
    fc = np.array([c["fc1"], c["fc2"]])
    # The last row's mode was decided with the previous step's torque: leave it out.
    states, modes, t = res.states[:-1], res.modes[:-1], res.t[:-1]
    hold = rp.holding_torques(states, modes, t, torque_fn, fp=fp, t_perturb=t_perturb)
    stuck = modes == 0
    assert np.all(states[:, 2:][stuck] == 0.0)
    assert np.all(np.abs(hold[stuck]) <= np.broadcast_to(fc, hold.shape)[stuck])
    moving = states[:, 2:] != 0.0
    assert np.all(np.sign(states[:, 2:][moving]) == modes[moving])
    for j in (0, 1):
        # While a joint stays stuck its angle must not move at all.
        both = stuck[1:, j] & stuck[:-1, j]
        assert np.all(np.diff(states[:, j])[both] == 0.0)


def test_accuracy_case_first_seconds_are_consistent():
    case = rp.ACCURACY_CASE
    res = rp.simulate_reference_full(rp.accuracy_case_torque, 3.0, case["dt"], case["q0"])
    _check_mode_consistency(res, rp.accuracy_case_torque)
    assert res.count("stick") >= 2 and res.count("slip") >= 2


def test_micro_slip_from_rest_does_not_stall():
    # At FP = 150, joint 2 at rest is pulled just past fc2 at t = 4.136 and slides for
    # under a step before it sticks again (and so on at the next few torque updates): the
    # stop event must not fire at the slide's own start.
    case = rp.ACCURACY_CASE
    res = rp.simulate_reference_full(rp.accuracy_case_torque, 4.2, case["dt"], case["q0"],
                                     fp=150.0, t_perturb=2.0)
    _check_mode_consistency(res, rp.accuracy_case_torque, fp=150.0, t_perturb=2.0)
    micro = [e for e in res.events if e.joint == 1 and 4.13 < e.t < 4.14]
    assert [e.kind for e in micro[:2]] == ["slip", "stick"]
    assert micro[0].t == 4.136 and 0.0 < micro[1].t - micro[0].t < case["dt"]


def test_reference_is_converged_in_tolerance(monkeypatch):
    case = rp.ACCURACY_CASE
    _, s1 = rp.simulate_reference(rp.accuracy_case_torque, 1.0, case["dt"], case["q0"])
    monkeypatch.setattr(rp, "RTOL", 1e-13)
    monkeypatch.setattr(rp, "ATOL", 1e-15)
    _, s2 = rp.simulate_reference(rp.accuracy_case_torque, 1.0, case["dt"], case["q0"])
    assert np.abs(s1 - s2).max() < 1e-11


def test_naive_rk4_converges_only_linearly():
    # docs/model.md: sign(0) = 0 with a fixed step chatters and is first order at best.
    case = rp.ACCURACY_CASE
    t_end = 2.0
    _, ref = rp.simulate_reference(rp.accuracy_case_torque, t_end, case["dt"], case["q0"])
    errors = []
    for h in (1e-3, 5e-4, 2.5e-4):
        _, s = rp.simulate_naive_rk4(rp.accuracy_case_torque, t_end, case["dt"], h, case["q0"])
        errors.append(float(np.abs(s[:, :2] - ref[:, :2]).max()))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    print(f"\nnaive RK4 angle errors {errors} at h = 1e-3, 5e-4, 2.5e-4; observed orders {orders}")
    assert np.all(orders < 1.5)
    assert errors[-1] > 1e-6  # far above the reference's own error


def test_random_cases_agree_with_fine_naive_rk4():
    # Two unrelated methods reaching the same Filippov solution: the naive scheme is off by
    # O(h) only, so at h = 2.5e-5 it must be within a few 1e-5 rad of the reference.
    rng = np.random.default_rng(7)
    for _ in range(3):
        a, w, b = rng.uniform(0.5, 3, 2), rng.uniform(0.5, 20, 2), rng.uniform(-1, 1, 2)

        def torque(t, a=a, w=w, b=b):
            return a[0] * math.sin(w[0] * t) + b[0], a[1] * math.cos(w[1] * t) + b[1]

        q0, qd0 = rng.uniform(-3, 3, 2), tuple(rng.choice([0.0, 0.5, -0.3], 2))
        res = rp.simulate_reference_full(torque, 1.0, 1e-3, q0, qd0)
        _check_mode_consistency(res, torque)
        assert res.count("stick") >= 1
        _, naive = rp.simulate_naive_rk4(torque, 1.0, 1e-3, 2.5e-5, q0, qd0)
        assert np.abs(naive[:, :2] - res.states[:, :2]).max() < 5e-5


@pytest.mark.slow
def test_accuracy_case_sticks_and_slips(accuracy_reference_full, accuracy_reference):
    res = accuracy_reference_full
    start = time.perf_counter()
    _check_mode_consistency(res, rp.accuracy_case_torque)
    counts = {(k, j): res.count(k, j) for k in ("stick", "slip", "reverse") for j in (0, 1)}
    print(f"\naccuracy case mode events (kind, joint): {counts} "
          f"(checked in {time.perf_counter() - start:.2f} s)")
    for e in res.events:
        print(f"  t = {e.t:.15g}  joint {e.joint + 1}  {e.kind}")
    for j in (0, 1):
        assert counts[("stick", j)] >= 1 and counts[("slip", j)] >= 1
    t, states = accuracy_reference
    assert len(t) == 10001 and states.shape == (10001, 4) and np.all(np.isfinite(states))


def test_fmi_harness_compiles_and_checks_its_arguments():
    exe = compile_harness()
    proc = subprocess.run([str(exe)], capture_output=True, text=True)
    assert proc.returncode == 2 and "usage" in proc.stderr
