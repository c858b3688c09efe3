"""Model exchange under fmpy's CVode against co-simulation: one friction mode logic for both."""

import math

import numpy as np
import pytest

from support import me_cvode
from references import reference_plant as rp

# The truth for a continuous input is co-simulation at a fine step holding each step's
# midpoint torque (error O(h^2)): at h = 0.1 ms it differs from h = 0.05 ms by 8e-11 rad
# on the accuracy case. The stated tolerance of model exchange against it:
ME_CS_TOL = 1e-5       # rad; measured worst 1.9e-9 (accuracy case), 9.8e-9 (programs)
RTOL = 1e-10           # CVode's relative tolerance
FC = (1.0256, 1.7842)  # the default friction levels, N.m
START = {"q1": 0.3, "q2": -0.5}


def _interpolated_accuracy_case(t_end, dt=1e-3):
    """The accuracy case's torques sampled every dt and interpolated linearly."""
    grid = np.arange(round(t_end / dt) + 1) * dt
    samples = np.array([rp.accuracy_case_torque(t) for t in grid])

    def torque(t):
        return np.interp(t, grid, samples[:, 0]), np.interp(t, grid, samples[:, 1])
    return grid, torque


def _check_clean_crossings(run):
    """Right after every event each indicator is strictly positive: a root finder sees the
    next switch as a sign change, never an indicator sitting on zero."""
    for event in run.events:
        assert min(event.indicators_after) > 0.0, event


@pytest.fixture(scope="module")
def accuracy_case_cs(fmu_files):
    grid, torque = _interpolated_accuracy_case(10.0)
    return grid, torque, me_cvode.cosim_midpoint(fmu_files, torque, 10.0, 1e-4, 10, START)


@pytest.mark.slow
@pytest.mark.parametrize("reinit", ["always", "when_changed"])
def test_accuracy_case_with_interpolated_inputs_matches_cosimulation(fmu_files, accuracy_case_cs,
                                                                      reinit):
    """fmpy restarts CVode after every event, fmusim only when the states changed: both
    must follow the same trajectory as co-simulation, with no solver abort."""
    grid, torque, cs = accuracy_case_cs
    run = me_cvode.run_me(fmu_files, torque, grid, START, rtol=RTOL, reinit=reinit)
    _check_clean_crossings(run)
    assert len(run.events) > 5  # the case sticks and slips
    np.testing.assert_allclose(run.states[:, :2], cs[:, :2], rtol=0, atol=ME_CS_TOL)


def test_stuck_joint_exactly_at_its_limit_slides_when_it_must(fmu_files):
    """tau1 = fc1 holds joint 1 exactly at its limit (indicator 0) until joint 2, driven by
    a falling torque, starts and pushes the demand on joint 1 beyond fc1: it must slide."""
    t_end = 1.5

    def torque(t):
        return FC[0], -0.5 - 2.0 * t
    grid = np.arange(round(t_end / 1e-3) + 1) * 1e-3
    cs = me_cvode.cosim_midpoint(fmu_files, torque, t_end, 1e-4, 10, START)
    assert abs(cs[-1, 0] - START["q1"]) > 10 * ME_CS_TOL, "joint 1 must move in co-simulation"
    for reinit in ("always", "when_changed"):
        run = me_cvode.run_me(fmu_files, torque, grid, START, rtol=RTOL, reinit=reinit)
        _check_clean_crossings(run)
        np.testing.assert_allclose(run.states[:, :2], cs[:, :2], rtol=0, atol=ME_CS_TOL)


def _program(seed):
    """A smooth random torque program: per joint a dominant sine of amplitude 1.3 to 2.5
    times the friction level (at least one period in the run), a ripple and a bias, so
    that each joint is released, stops and sticks again."""
    rng = np.random.default_rng(seed)
    fc = np.array(FC)
    bias = rng.uniform(-0.3, 0.3, 2) * fc
    amp = np.column_stack([rng.uniform(1.3, 2.5, 2), rng.uniform(0.0, 0.5, 2)]) * fc[:, None]
    omega = np.column_stack([rng.uniform(2.0, 5.0, 2), rng.uniform(5.0, 12.0, 2)])
    phase = rng.uniform(0.0, 2.0 * math.pi, (2, 2))

    def torque(t):
        return tuple(bias[i] + sum(amp[i, j] * math.sin(omega[i, j] * t + phase[i, j])
                                   for j in range(2)) for i in range(2))
    q0 = rng.uniform(-1.0, 1.0, 2)
    return torque, {"q1": q0[0], "q2": q0[1]}


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(20))
def test_random_torque_programs_match_cosimulation(fmu_files, seed):
    t_end, h, every = 3.0, 2e-4, 10
    torque, start = _program(seed)
    cs = me_cvode.cosim_midpoint(fmu_files, torque, t_end, h, every, start)
    # the program sticks and slips both joints (a stuck joint's velocity is exactly 0)
    for i in (2, 3):
        assert np.any(cs[:, i] == 0.0) and np.any(cs[:, i] != 0.0), seed
    grid = np.arange(len(cs)) * h * every
    run = me_cvode.run_me(fmu_files, torque, grid, start, rtol=RTOL,
                          reinit="always" if seed % 2 else "when_changed")
    _check_clean_crossings(run)
    np.testing.assert_allclose(run.states[:, :2], cs[:, :2], rtol=0, atol=ME_CS_TOL)


def test_fp_set_after_initialisation_acts_at_t_perturb(fmu_files):
    """In model exchange t_perturb is a time event; FP = 2 and t_perturb = 0.7 set in the
    first event mode (the default t_perturb = 0 already past) act from 0.7."""
    t_end = 1.2

    def torque(t):
        return 2.5 * math.sin(1.3 * t) + 0.5, 3.0 * math.cos(2.1 * t)
    perturbation = {"FP": 2.0, "t_perturb": 0.7}
    cs = me_cvode.cosim_midpoint(fmu_files, torque, t_end, 1e-4, 10,
                                 dict(START, **perturbation))
    grid = np.arange(len(cs)) * 1e-3
    run = me_cvode.run_me(fmu_files, torque, grid, START, rtol=RTOL,
                          parameters_after_init=perturbation)
    _check_clean_crossings(run)
    assert any(abs(e.time - 0.7) < 1e-12 for e in run.events)
    np.testing.assert_allclose(run.states[:, :2], cs[:, :2], rtol=0, atol=ME_CS_TOL)
    # the test can tell: FP from 0 is visibly different
    early = me_cvode.cosim_midpoint(fmu_files, torque, t_end, 1e-4, 10,
                                    dict(START, FP=2.0, t_perturb=0.0))
    assert np.abs(early[:, :2] - cs[:, :2]).max() > 100 * ME_CS_TOL
