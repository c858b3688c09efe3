"""Tests of scara_cosim.sim.metrics against closed-form integrals and their trapezoid error.

Error model. For samples of a smooth g on [0, T] at uniform step h, Euler-Maclaurin gives
``T_h - I = h^2/12 (g'(T) - g'(0)) - h^4/720 (g'''(T) - g'''(0)) + ...``. With
``e = a exp(-t/tau)``, T = 20 tau and h = 1e-3 every term at T carries exp(-40) ~ 4e-18
and the integral's tail beyond T is as small, so:

- ISE:  g = a^2 exp(-2t/tau), I = a^2 tau/2, g'(0) = -2 a^2/tau
  -> ``ISE_h = a^2 tau/2 + h^2 a^2/(6 tau) - h^4 a^2/(90 tau^3)``, relative error h^2/(3 tau^2).
- ITSE: g = a^2 t exp(-2t/tau), I = a^2 tau^2/4, g'(0) = a^2
  -> ``ITSE_h = a^2 tau^2/4 - h^2 a^2/12 + O(h^4)``, relative error h^2/(3 tau^2) again.
- IAE:  |e| decays only like exp(-20) ~ 2e-9 at T, so compare with the integral over
  [0, T]: I = |a| tau (1 - exp(-20)), error +h^2 |a|/(12 tau); ITAE: I = |a| tau^2
  (1 - 21 exp(-20)), error -h^2 |a|/12 (end-point terms at T are ~1e-15 relative).

The tests check the bound |relative error| <= h^2/(3 tau^2) and, more sharply, that the
computed value equals exact + leading h^2 term to rtol 1e-10 (the O(h^4) remainder is
below 1e-12 relative for tau >= 0.4 and summation rounding is ~1e-14).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from scara_cosim.sim.metrics import TrackingMetrics, tracking_metrics, trapezoid

H = 1e-3
CASES = [(1.0, 1.0), (0.05, 2.5), (-3.0, 0.4)]


def _exp_run(a: float, tau: float):
    n = int(round(20.0 * tau / H))
    t = np.linspace(0.0, n * H, n + 1)
    e = a * np.exp(-t / tau)
    return t, e


@pytest.mark.parametrize(("a", "tau"), CASES)
def test_ise_itse_of_exponential_within_trapezoid_bound(a, tau):
    t, e = _exp_run(a, tau)
    m = tracking_metrics(t, e, 0.5 * e)
    bound = H**2 / (3.0 * tau**2)
    ise, itse = a**2 * tau / 2.0, a**2 * tau**2 / 4.0
    assert abs(m.ise_x / ise - 1.0) <= bound
    assert abs(m.itse_x / itse - 1.0) <= bound
    # The error is the predicted leading Euler-Maclaurin term, not just below the bound.
    np.testing.assert_allclose(m.ise_x, ise + H**2 * a**2 / (6.0 * tau), rtol=1e-10)
    np.testing.assert_allclose(m.itse_x, itse - H**2 * a**2 / 12.0, rtol=1e-10)
    # y = e/2 scales the squared indexes by exactly 1/4.
    np.testing.assert_allclose(m.ise_y, m.ise_x / 4.0, rtol=1e-14)
    np.testing.assert_allclose(m.itse_y, m.itse_x / 4.0, rtol=1e-14)


@pytest.mark.parametrize(("a", "tau"), CASES)
def test_iae_itae_of_exponential(a, tau):
    t, e = _exp_run(a, tau)
    m = tracking_metrics(t, e, e)
    aa, tail = abs(a), np.exp(-20.0)
    iae, itae = aa * tau * (1.0 - tail), aa * tau**2 * (1.0 - 21.0 * tail)
    np.testing.assert_allclose(m.iae_x, iae + H**2 * aa / (12.0 * tau), rtol=1e-10)
    np.testing.assert_allclose(m.itae_x, itae - H**2 * aa / 12.0, rtol=1e-10)
    np.testing.assert_allclose(m.peak_x, aa, rtol=0, atol=0)
    np.testing.assert_allclose(m.peak_norm, np.sqrt(2.0) * aa, rtol=1e-15)


@pytest.mark.parametrize(("cx", "cy"), [(0.02, -0.01), (-1.5, 0.0), (0.0, 3.0)])
def test_constant_errors_on_nonuniform_grid(cx, cy):
    # The trapezoid is exact for integrands linear in t, so these hold to rounding.
    rng = np.random.default_rng(7)
    t = np.sort(np.concatenate(([2.0, 9.0], rng.uniform(2.0, 9.0, 500))))
    m = tracking_metrics(t, np.full_like(t, cx), np.full_like(t, cy))
    t0, t1 = t[0], t[-1]
    for c, ise, itse, iae, itae, rms, peak in (
        (cx, m.ise_x, m.itse_x, m.iae_x, m.itae_x, m.rms_x, m.peak_x),
        (cy, m.ise_y, m.itse_y, m.iae_y, m.itae_y, m.rms_y, m.peak_y),
    ):
        np.testing.assert_allclose(ise, c**2 * (t1 - t0), rtol=1e-13, atol=0)
        np.testing.assert_allclose(itse, c**2 * (t1**2 - t0**2) / 2.0, rtol=1e-13, atol=0)
        np.testing.assert_allclose(iae, abs(c) * (t1 - t0), rtol=1e-13, atol=0)
        np.testing.assert_allclose(itae, abs(c) * (t1**2 - t0**2) / 2.0, rtol=1e-13, atol=0)
        np.testing.assert_allclose(rms, abs(c), rtol=1e-13, atol=0)
        assert peak == abs(c)
    np.testing.assert_allclose(m.duration, 7.0, rtol=1e-15)
    np.testing.assert_allclose(m.peak_norm, np.hypot(cx, cy), rtol=1e-15)


@pytest.mark.parametrize(
    ("tau", "effort", "tv"),
    [
        # Constant torque: effort c^2 T, no variation.
        (np.tile([2.0, -3.0], (11, 1)), (4.0, 9.0), (0.0, 0.0)),
        # Alternating +-1 (pure chattering): 10 jumps of 2 each.
        (np.stack([(-1.0) ** np.arange(11), np.zeros(11)], axis=1), (1.0, 0.0), (20.0, 0.0)),
        # One step from 0 to 5 at t = 0.5: effort 25 * 0.5 under the hold; variation 5.
        (np.stack([np.r_[np.zeros(5), np.full(6, 5.0)], np.zeros(11)], axis=1),
         (12.5, 0.0), (5.0, 0.0)),
    ],
)
def test_torque_effort_and_total_variation(tau, effort, tv):
    t = np.linspace(0.0, 1.0, 11)
    m = tracking_metrics(t, np.zeros(11), np.zeros(11), tau=tau)
    np.testing.assert_allclose((m.effort_1, m.effort_2), effort, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose((m.tv_1, m.tv_2), tv, rtol=1e-14, atol=0)


def test_to_dict_layout_and_no_torque():
    t = np.linspace(0.0, 1.0, 5)
    m = tracking_metrics(t, np.ones(5), 2.0 * np.ones(5))
    d = m.to_dict()
    assert isinstance(m, TrackingMetrics)
    for key in ("ise", "itse", "iae", "itae", "peak", "rms"):
        assert set(d[key]) == {"x", "y"}
    assert d["ise"] == {"x": 1.0, "y": 4.0}
    assert d["effort"] == {"tau1": None, "tau2": None}
    assert d["torque_tv"] == {"tau1": None, "tau2": None}
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.ise_x = 0.0  # type: ignore[misc]


@pytest.mark.parametrize(
    ("t", "ex", "ey", "tau", "match"),
    [
        ([0.0], [0.0], [0.0], None, "at least 2"),
        ([0.0, 1.0], [0.0], [0.0, 0.0], None, "shape"),
        ([0.0, 0.0], [0.0, 0.0], [0.0, 0.0], None, "increasing"),
        ([0.0, 1.0], [np.nan, 0.0], [0.0, 0.0], None, "ex contains non-finite"),
        ([0.0, 1.0], [0.0, 0.0], [0.0, 0.0], [[0.0, 0.0]], "tau must have shape"),
    ],
)
def test_bad_input_raises(t, ex, ey, tau, match):
    with pytest.raises(ValueError, match=match):
        tracking_metrics(np.array(t), np.array(ex), np.array(ey), tau=tau)


def test_trapezoid_matches_numpy():
    t = np.array([0.0, 0.1, 0.5, 2.0])
    g = np.array([1.0, -2.0, 3.0, 0.5])
    np.testing.assert_allclose(trapezoid(g, t), np.trapezoid(g, t), rtol=1e-15)


_THREADS_SCRIPT = """
import numpy as np
from scara_cosim.sim.metrics import tracking_metrics
t = np.arange(260001) * 1e-3
ex, ey = 0.01 * np.sin(0.3 * t) * np.exp(-t / 90), 0.02 * np.cos(0.7 * t)
tau = np.column_stack([np.sin(t), 3.0 * np.cos(2.0 * t)])
print(repr(tracking_metrics(t, ex, ey, tau)))
"""


def test_indexes_do_not_depend_on_the_blas_thread_count():
    """A worker of a Dask cluster runs BLAS on one thread, a plain process on all cores:
    the indexes of one run must be the same numbers in both (a multi-threaded BLAS dot
    once summed them in another order, so the last bits changed with the thread count)."""
    import os
    import subprocess
    import sys

    out = {}
    for threads in ("1", "2"):
        env = {**os.environ, "OPENBLAS_NUM_THREADS": threads, "OMP_NUM_THREADS": threads}
        out[threads] = subprocess.run([sys.executable, "-c", _THREADS_SCRIPT], env=env,
                                      capture_output=True, text=True, check=True).stdout
    assert out["1"] == out["2"]


def test_trapezoid_of_a_long_run_is_the_correctly_rounded_sum_within_rounding():
    import math

    t = np.arange(130001) * 1e-3
    g = np.exp(-t / 40.0) * (1.0 + 0.5 * np.sin(t))
    exact_sum = math.fsum((np.diff(t) * 0.5 * (g[1:] + g[:-1])).tolist())
    np.testing.assert_allclose(trapezoid(g, t), exact_sum, rtol=1e-14)
