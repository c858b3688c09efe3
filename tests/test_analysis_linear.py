"""Frozen-time linearisation of the closed loops (scara_cosim.analysis.linear.closed_loop/linearize/fp_sweep) against closed forms and an independent model."""

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from scara_cosim.analysis.linear.closed_loop import REFERENCE_PARAMETER, check_plant_jacobian, controller_system
from scara_cosim.analysis.linear.fp_stability import linear_stability_limit, sweep_fp
from scara_cosim.analysis.linear.linearisation import closed_loop_matrix, controller_poles, linearisation_points
from scara_cosim.analysis.settings import DIFFERENCE_STEP, RICHARDSON
from scara_cosim.control.registry import make_controller
from scara_cosim.model.dynamics import fp_ceiling
from scara_cosim.model.parameters import nominal_parameters
from scara_cosim.model.trajectory import Q1D_DOT, Q2D_DOT

# Stated tolerances: poles to 1e-6 (absolute, rad/s); A matrices to 1e-6 relative to
# max(1, largest entry of the row).
POLE_TOL = 1e-6
A_TOL = 1e-6


@pytest.fixture(scope="module")
def fmu(fmu_path):
    return str(fmu_path)


@pytest.fixture(scope="module")
def points():
    return linearisation_points(24)


def _assert_same_poles(computed, expected, tol=POLE_TOL):
    computed, expected = np.asarray(computed), np.asarray(expected)
    assert computed.shape == expected.shape
    cost = np.abs(computed[:, None] - expected[None, :])
    rows, cols = linear_sum_assignment(cost)
    worst = cost[rows, cols].max()
    assert worst < tol, f"poles {np.sort_complex(computed)} vs {np.sort_complex(expected)}"


def test_points_avoid_zero_velocity(points):
    assert len(points) >= 24
    for p in points:
        r = p.reference
        assert min(abs(r[Q1D_DOT]), abs(r[Q2D_DOT])) >= 2e-3
    ts = [p.t for p in points]
    assert ts == sorted(ts) and ts[-1] - ts[0] > 100.0  # spread over the 125.7 s period


def test_plant_block_jacobian_matches_fmu_directional_derivatives(points, fmu):
    params = nominal_parameters()
    for fp, p in zip((1.0, 1.0, 40.0, 150.0), points[::6]):
        chk = check_plant_jacobian(p.plant_state(), (2.5, -1.5),
                                   dataclasses.replace(params, FP=fp), fmu=fmu)
        assert chk.max_rel_error < 1e-6, chk


def test_controller_block_calls_the_same_object():
    ctrl = make_controller("smcd")
    calls = []
    original = ctrl.torque

    def spy(t, xc, y, r):
        calls.append(t)
        return original(t, xc, y, r)

    ctrl.torque = spy  # an instance attribute: seen only if the block calls this object
    block = controller_system(ctrl)
    y = np.arange(4, dtype=float) * 0.01
    frozen = {REFERENCE_PARAMETER: np.arange(4, 16, dtype=float) * 0.01}
    out = block.output(0.5, np.array([0.1, -0.2]), y, params=frozen)
    assert calls == [0.5]
    np.testing.assert_array_equal(out, original(0.5, [0.1, -0.2], y,
                                                frozen[REFERENCE_PARAMETER]))
    np.testing.assert_array_equal(block.dynamics(0.5, np.zeros(2), y, params=frozen),
                                  ctrl.state_derivative(0.5, np.zeros(2), y,
                                                        frozen[REFERENCE_PARAMETER]))


def test_frozen_loop_linearises_states_alone_to_the_same_a_as_reference_inputs(points, fmu):
    """The reference as a parameter gives, bit for bit, the A of a loop that takes it as
    12 inputs (the inputs add B, C, D columns, never a column of A)."""
    import control

    from scara_cosim.analysis.linear.closed_loop import REFERENCE_NAMES, STATE_NAMES, INPUT_NAMES, plant_system
    from scara_cosim.fmi.plant_pool import model_exchange_plant

    ctrl = make_controller("smcd")
    point = points[5]

    def outfcn(t, x, u, params):
        return np.array(ctrl.torque(t, x, u[:4], u[4:]), dtype=float)

    def updfcn(t, x, u, params):
        return np.array(ctrl.state_derivative(t, x, u[:4], u[4:]), dtype=float)

    with model_exchange_plant(point.plant_state(), None, fmu) as plant:
        fed = control.nlsys(updfcn, outfcn, inputs=list(STATE_NAMES + REFERENCE_NAMES),
                            outputs=list(INPUT_NAMES), states=["z1", "z2"], name="c")
        loop = control.interconnect(
            [plant_system(plant), fed], inplist=list(REFERENCE_NAMES),
            inputs=list(REFERENCE_NAMES), outlist=list(STATE_NAMES), outputs=list(STATE_NAMES))
        x0 = np.concatenate((point.plant_state(), ctrl.initial_state()))
        a_inputs = control.linearize(loop, x0, point.reference, t=point.t,
                                     eps=DIFFERENCE_STEP).A
    a_frozen = closed_loop_matrix(ctrl, point, fmu=fmu, richardson=False)
    assert np.array_equal(a_frozen, a_inputs)


def test_inverse_dynamics_poles_are_the_design_roots(points, fmu):
    kp, kv = (40.0, 25.0), (10.0, 7.0)
    ctrl = make_controller("id", kp=kp, kv=kv)
    expected = np.concatenate([np.roots([1.0, v, p]) for p, v in zip(kp, kv)])
    res = controller_poles(ctrl, points, fmu=fmu)
    assert len(res.points) == len(points)
    for pp in res.points:
        _assert_same_poles(pp.poles, expected)


@pytest.mark.parametrize("gains", [
    {},  # the paper's lp=0.1, li=70, ld=0.5, beta=0.6, delta=1.2
    {"lp": (0.1, 2.0), "li": (70.0, 30.0), "ld": (0.5, 0.8), "beta": (0.6, 0.4),
     "delta": (1.2, 3.0)},
], ids=["paper", "per-joint"])
def test_smcd_poles_are_surface_roots_and_reaching_pole(points, fmu, gains):
    ctrl = make_controller("smcd", **gains)
    g = ctrl.gains()
    # With the exact model qdd = (lp ed + li e)/ld + qdd_d + (delta/ld) sigma(s), so
    # ed' = -(lp ed + li e)/ld - (delta/ld) sigma(s) and s' = lp ed + li e + ld ed'
    # = -delta sigma(s), sigma(s) = s/(|s| + beta), sigma'(0) = 1/beta: s' = -(delta/beta) s.
    # In (z, e, s) the system is triangular: s decoupled, (z, e) with z' = e,
    # ld e' = -(li z + lp e) + s, whose poles are the roots of ld r^2 + lp r + li.
    expected = []
    for lp, li, ld, beta, delta in zip(g["lp"], g["li"], g["ld"], g["beta"], g["delta"]):
        expected += list(np.roots([ld, lp, li])) + [-delta / beta]
    res = controller_poles(ctrl, points, fmu=fmu)
    for pp in res.points:
        assert pp.poles.size == 6
        _assert_same_poles(pp.poles, np.array(expected))


# --- an independent plant, written again from docs/model.md -------------------------

def _plant_rhs(x, tau, p, fp):
    q2, w1, w2 = x[1], x[2], x[3]
    c2, s2 = math.cos(q2), math.sin(q2)
    m = np.array([[p.M11_0 + p.M11_c2 * c2, fp * p.M12_0 + p.M12_c2 * c2],
                  [fp * p.M12_0 + p.M12_c2 * c2, fp * p.M22_0]])
    c = np.array([[p.C11_0 - p.C11_s2 * s2 * w2, -p.C12_s2 * s2 * (w1 + w2)],
                  [p.C21_s2 * s2 * w1, p.C22_0]])
    f = np.array([p.fc1 * np.sign(w1), p.fc2 * np.sign(w2)])
    qdd = np.linalg.solve(m, np.asarray(tau) - c @ np.array([w1, w2]) - f)
    return np.array([w1, w2, qdd[0], qdd[1]])


def _loop(ctrl, x, r, p, fp):
    """The closed loop on the independent plant with the controller object itself.

    The laws are checked on their own (tests/test_controllers.py); what the FMU's loop is
    compared with here is the plant and the interconnection, not a second copy of a law.
    """
    n = ctrl.n_states
    tau = ctrl.torque(0.0, x[4:4 + n], x[:4], r)
    xc_rate = np.asarray(ctrl.state_derivative(0.0, x[4:4 + n], x[:4], r), dtype=float)
    return np.concatenate((_plant_rhs(x[:4], tau, p, fp), xc_rate))


def _central_jacobian(fun, x0, h):
    def d(step):
        cols = []
        for j in range(x0.size):
            dx = np.zeros_like(x0)
            dx[j] = step
            cols.append((fun(x0 + dx) - fun(x0 - dx)) / (2.0 * step))
        return np.array(cols).T
    # The reaching law's curvature jumps at s = 0, which leaves a first-order error in a
    # central difference; 2 D(h/2) - D(h) removes it and keeps O(h^2) elsewhere.
    return 2.0 * d(h / 2.0) - d(h)


def _assert_close_rows(a, b):
    scale = np.maximum(1.0, np.abs(b).max(axis=1, keepdims=True))
    worst = (np.abs(a - b) / scale).max()
    assert worst < A_TOL, f"worst scaled difference {worst:.2e}"


def test_poles_record_their_differencing_and_the_analysis_refuses_a_mix(points, fmu):
    from scara_cosim.analysis.poles.survey import _differencing

    plain = controller_poles("id", points[:2], fmu=fmu, eps=4e-7, richardson=False)
    default = controller_poles("id", points[:2], fmu=fmu)
    assert (plain.eps, plain.richardson) == (4e-7, False)
    assert _differencing([default, default]) == {"eps": DIFFERENCE_STEP, "richardson": RICHARDSON}
    with pytest.raises(ValueError, match="mix finite-difference settings"):
        _differencing([default, plain])


def test_pd_linearisation_matches_independent_model(points, fmu):
    p = nominal_parameters()
    ctrl = make_controller("pd")
    for pt in points[::4]:
        a_ctrl = closed_loop_matrix(ctrl, pt, fmu=fmu)
        x0 = pt.plant_state()
        a_ind = _central_jacobian(lambda x, pt=pt: _loop(ctrl, x, pt.reference, p, 1.0), x0, 1e-6)
        _assert_close_rows(a_ctrl, a_ind)


def test_perturbed_smcd_matches_independent_model(points, fmu):
    """The plant with FP set and the nominal SMCD: same A as the independent model."""
    p = nominal_parameters()
    fp = 1.5
    ctrl = make_controller("smcd")
    for pt in points[::6]:
        a_ctrl = closed_loop_matrix(ctrl, pt, dataclasses.replace(p, FP=fp), fmu=fmu)
        x0 = np.concatenate((pt.plant_state(), np.zeros(2)))
        a_ind = _central_jacobian(lambda x, pt=pt: _loop(ctrl, x, pt.reference, p, fp), x0, 1e-6)
        _assert_close_rows(a_ctrl, a_ind)
        np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(a_ctrl)),
                                   np.sort_complex(np.linalg.eigvals(a_ind)), atol=1e-5)


def test_pd_limit_verdict_agrees_with_the_independent_model(points, fmu):
    """PD is stable up to the ceiling: the largest real part at the top of the scan, from
    the FMU's loop, is that of the loop on the independent plant there, and negative."""
    lim = linear_stability_limit("pd", points, tol=0.1, fmu=fmu)
    assert lim.ceiling == fp_ceiling()
    # The scan reaches up to the ceiling: the verdict covers the whole physical range.
    assert lim.fp_stable is not None and lim.ceiling - lim.fp_stable < 0.1
    p, top, pd = nominal_parameters(), lim.fp_stable, make_controller("pd")
    independent = max(
        np.linalg.eigvals(_central_jacobian(lambda x, pt=pt: _loop(pd, x, pt.reference, p, top),
                                            pt.plant_state(), 1e-6)).real.max()
        for pt in points)
    print(f"PD at FP {top:.2f}: max Re {lim.max_real_at_ceiling!r} (independent {independent!r})")
    assert independent < 0.0 and lim.stable_to_ceiling and lim.fp_limit is None
    assert lim.max_real_at_ceiling == pytest.approx(independent, abs=POLE_TOL)


def test_smcd_limit_bracket_is_consistent(points, fmu):
    pts = points[::3]
    sweep = sweep_fp("smcd", (1.0, 2.0, 10.0), pts, fmu=fmu)
    lim = linear_stability_limit("smcd", pts, tol=0.1, sweep=sweep, fmu=fmu)
    assert lim.fp_limit is not None and lim.fp_stable is not None
    assert 0.0 < lim.fp_limit - lim.fp_stable <= 0.1
    nominal = nominal_parameters()
    at = {fp: controller_poles("smcd", pts, dataclasses.replace(nominal, FP=fp), fmu=fmu)
          for fp in (lim.fp_stable, lim.fp_limit)}
    assert at[lim.fp_stable].max_real < 0.0 <= at[lim.fp_limit].max_real
