"""The sampled-data loop's math (scara_cosim.analysis.sampled.discrete) against closed forms: ZOH poles, the Jury limit, known margins and disk margins."""

import math

import numpy as np
import pytest

from scara_cosim.analysis.sampled.discrete import (LoopSystems, dt_limit, first_unstable, loop_margins,
                                   spectral_radius, zoh)

# Stated tolerances: poles to 1e-12 (absolute), limits in dt to 1e-9 (relative), margins
# to 1e-9 relative, the disk margin to 1e-9 relative.
POLE_TOL, LIMIT_TOL, MARGIN_TOL = 1e-12, 1e-9, 1e-9
DT_GRID = np.geomspace(1e-5, 2.0, 41)


def double_integrator_pd(kp: float, kd: float) -> LoopSystems:
    """x'' = u with u = -kp x - kd x' (a PD on a unit mass)."""
    return LoopSystems.static([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], [[-kp, -kd]])


def zoh_characteristic(kp: float, kd: float, h: float) -> list[float]:
    """Derived by hand: Phi = [[1, h], [0, 1]], Gamma = [h^2/2, h]; the loop's
    det(zI - Phi + Gamma K) = z^2 - (2 - kd h - kp h^2/2) z + (1 - kd h + kp h^2/2)."""
    return [1.0, -(2.0 - kd * h - kp * h * h / 2.0), 1.0 - kd * h + kp * h * h / 2.0]


def jury_limit(kp: float, kd: float) -> float:
    """The smallest h > 0 at which a Jury condition of z^2 + a1 z + a0 fails.

    p(1) = kp h^2 > 0 always; p(-1) = 4 - 2 kd h > 0 until h = 2/kd; a0 < 1 until
    h = 2 kd/kp; a0 > -1 until a root of kp h^2/2 - kd h + 2 = 0, if it has real ones.
    """
    bounds = [2.0 / kd, 2.0 * kd / kp]
    disc = kd * kd - 4.0 * kp
    if disc >= 0.0:
        bounds += [(kd - math.sqrt(disc)) / kp]
    return min(bounds)


@pytest.mark.parametrize("kp, kd, h", [(100.0, 5.0, 1e-3), (100.0, 5.0, 0.05),
                                       (10.0, 5.0, 0.3), (400.0, 2.0, 0.004)])
def test_zoh_pd_on_a_double_integrator_has_the_analytic_discrete_poles(kp, kd, h):
    computed = np.sort_complex(np.linalg.eigvals(double_integrator_pd(kp, kd).sampled(h)))
    expected = np.sort_complex(np.roots(zoh_characteristic(kp, kd, h)))
    assert np.max(np.abs(computed - expected)) < POLE_TOL, (computed, expected)


@pytest.mark.parametrize("kp, kd", [(100.0, 5.0),    # a0 < 1 binds: h < 2 kd/kp = 0.1
                                    (10.0, 5.0),     # p(-1) > 0 binds: h < 2/kd = 0.4
                                    (400.0, 2.0)])   # a0 < 1 binds: 0.01
def test_the_dt_limit_is_the_jury_criterion_to_1e9(kp, kd):
    loop = double_integrator_pd(kp, kd)
    limit, radii = dt_limit(lambda h: spectral_radius(loop.sampled(h)), DT_GRID, rtol=1e-12)
    expected = jury_limit(kp, kd)
    assert limit.stable < expected <= limit.limit
    assert abs(limit.limit - expected) / expected < LIMIT_TOL
    assert limit.monotone and radii.shape == DT_GRID.shape
    assert np.all(radii[DT_GRID < expected] < 1.0)


def test_a_loop_stable_over_the_whole_range_has_no_limit():
    limit = first_unstable([1.0, 2.0, 3.0], [False, False, False], lambda x: False, 0.1)
    assert limit.limit is None and limit.stable == 3.0
    bottom = first_unstable([1.0, 2.0], [True, True], lambda x: True, 0.1)
    assert bottom.limit == 1.0 and bottom.stable is None
    with pytest.raises(ValueError, match=r"tol=0 must be > 0"):
        first_unstable([1.0, 2.0], [False, True], lambda x: True, 0)
    with pytest.raises(ValueError, match=r"the dt grid \[0.1, 0.05\] must be positive"):
        dt_limit(lambda h: 0.0, np.array([0.1, 0.05]))


@pytest.mark.parametrize("kp, kd, h", [(100.0, 5.0, 0.01), (10.0, 5.0, 0.1)])
def test_the_sampled_gain_margin_is_where_p_of_minus_one_vanishes(kp, kd, h):
    """Scaling the law by g: a0 = 1 - g kd h + g kp h^2/2 < 1 holds for every g while
    h < 2 kd/kp, and p(-1) = 4 - 2 g kd h vanishes at g = 2/(kd h): the loop is lost at
    z = -1, the Nyquist frequency."""
    margins = loop_margins(double_integrator_pd(kp, kd), h)
    expected = 2.0 / (kd * h)
    assert abs(margins.gain[0] - expected) / expected < MARGIN_TOL
    at_margin = double_integrator_pd(kp * expected, kd * expected).sampled(h)
    assert abs(spectral_radius(at_margin) - 1.0) < 1e-9


def test_the_margins_of_a_third_order_loop_are_the_hand_derived_ones():
    """L = k/(s(s+1)(s+2)), k = 2: the phase crosses -180 deg at w = sqrt(2), where
    |L| = k/6, so GM = 6/k = 3; |L| = 1 where w^2 (w^2 + 1)(w^2 + 4) = k^2, a cubic in
    u = w^2, and PM = 90 - atan(w) - atan(w/2) deg."""
    k = 2.0
    plant = LoopSystems.static([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, -2.0, -3.0]],
                              [[0.0], [0.0], [1.0]], [[-k, 0.0, 0.0]])
    margins = loop_margins(plant, None)
    u = max(r.real for r in np.roots([1.0, 5.0, 4.0, -k * k]) if abs(r.imag) < 1e-12)
    w = math.sqrt(u)
    expected_pm = 90.0 - math.degrees(math.atan(w) + math.atan(w / 2.0))
    assert abs(margins.gain[0] - 6.0 / k) / 3.0 < MARGIN_TOL
    assert abs(margins.phase[0] - expected_pm) / expected_pm < MARGIN_TOL
    assert margins.gain_lower == (0.0,)


def second_order_loop(k: float) -> tuple[list, list, list]:
    """L = k/(s(s+1)) as (a, b, kx)."""
    return [[0.0, 1.0], [0.0, -1.0]], [[0.0], [1.0]], [[-k, 0.0]]


@pytest.mark.parametrize("k", [0.5, 1.0, 4.0])
def test_the_disk_margin_of_k_over_s_s_plus_1_is_2_over_sqrt_1_plus_4k(k):
    """S - T = (s^2 + s - k)/(s^2 + s + k); |S - T|^2 = 1 + 4 k u/((k - u)^2 + u) with
    u = w^2, largest at u = k, where it is 1 + 4k: alpha = 2/sqrt(1 + 4k)."""
    margins = loop_margins(LoopSystems.static(*second_order_loop(k)), None)
    expected = 2.0 / math.sqrt(1.0 + 4.0 * k)
    assert abs(margins.disk - expected) / expected < MARGIN_TOL


def test_the_multi_loop_disk_margin_of_two_decoupled_loops_is_the_smaller_one():
    """Two independent loops k1/(s(s+1)) and k2/(s(s+1)): S - I/2 is diagonal, so its
    structured singular value under diagonal perturbations is the larger entry."""
    k1, k2 = 1.0, 4.0
    a = np.zeros((4, 4))
    a[0, 1] = a[2, 3] = 1.0
    a[1, 1] = a[3, 3] = -1.0
    b = np.zeros((4, 2))
    b[1, 0] = b[3, 1] = 1.0
    kx = np.zeros((2, 4))
    kx[0, 0], kx[1, 2] = -k1, -k2
    margins = loop_margins(LoopSystems.static(a, b, kx), None)
    expected = 2.0 / math.sqrt(1.0 + 4.0 * max(k1, k2))
    assert abs(margins.disk - expected) / expected < MARGIN_TOL
    assert margins.gain == (math.inf, math.inf)   # a second-order loop never reaches -180


def test_the_sampled_loop_tends_to_the_continuous_one_as_dt_goes_to_0():
    """A law with a state (the integral of the error, as the SMCD's) stepped by forward
    Euler: log(z)/dt approaches the continuous poles with an error of order dt."""
    a = [[0.0, 1.0], [0.0, -0.5]]
    loop = LoopSystems(0.0, np.array(a), np.array([[0.0], [1.0]]), np.array([[-30.0, -6.0]]),
                      np.array([[-40.0]]), np.array([[1.0, 0.0]]), np.zeros((1, 1)))
    continuous = np.sort_complex(np.linalg.eigvals(loop.continuous()))
    errors = []
    for dt in (1e-3, 1e-4, 1e-5):
        s = np.sort_complex(np.log(np.linalg.eigvals(loop.sampled(dt)).astype(complex)) / dt)
        errors.append(np.max(np.abs(s - continuous)))
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-3 and errors[1] / errors[2] > 8.0   # first order in dt


def test_the_zoh_matrices_are_python_controls_sample_system():
    import control

    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(4, 4)), rng.normal(size=(4, 2))
    phi, gamma = zoh(a, b, 0.01)
    sampled = control.sample_system(control.ss(a, b, np.eye(4), np.zeros((4, 2))), 0.01,
                                    method="zoh")
    assert np.max(np.abs(phi - sampled.A)) < 1e-14
    assert np.max(np.abs(gamma - sampled.B)) < 1e-14
