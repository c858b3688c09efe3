"""Sliding-surface analysis (scara_cosim.analysis.linear.surface) against closed-form roots and damping."""

import dataclasses
import math

import numpy as np
import pytest

from scara_cosim.analysis.linear.surface import analyse_surface, surface_gains
from scara_cosim.control.registry import make_controller
from scara_cosim.control.surface_design import design_surface
from scara_cosim.study.specs import study_specs

PAPER_SURFACE = surface_gains(make_controller("smcd"))  # the paper's values, from the law
DESIGNED_SURFACE = surface_gains(study_specs(["smcd-designed"])[0].build())

# Stated tolerance for closed-form comparisons.
TOL = 1e-9


def test_hand_checked_case():
    # ld=1, lp=3, li=2: s^2 + 3 s + 2 = (s + 1)(s + 2)
    a = analyse_surface(lp=3.0, li=2.0, ld=1.0)
    np.testing.assert_allclose(sorted(r.real for r in a.roots), [-2.0, -1.0], atol=TOL)
    assert all(abs(r.imag) < TOL for r in a.roots)
    assert a.zeta == pytest.approx(3.0 / (2.0 * math.sqrt(2.0)), abs=TOL)  # 1.0607
    assert a.zeta == pytest.approx(1.0607, abs=1e-4)
    assert a.omega_n == pytest.approx(math.sqrt(2.0), abs=TOL)
    assert a.condition_met
    assert a.discriminant == pytest.approx(1.0, abs=TOL)
    np.testing.assert_allclose(a.pole_damping, [1.0, 1.0], atol=TOL)
    np.testing.assert_allclose(sorted(a.pole_wn), [1.0, 2.0], atol=TOL)
    assert a.decay_time_constant == pytest.approx(1.0, abs=TOL)


def _numpy_roots(g):
    """Independent truth: the eigenvalues of the companion matrix of ld r^2 + lp r + li."""
    roots = np.roots([g["ld"], g["lp"], g["li"]])
    return sorted(roots, key=lambda z: (z.real, z.imag))


def _distinct_and_real(roots) -> bool:
    scale = max(abs(r) for r in roots)
    return bool(all(abs(r.imag) < 1e-9 * scale for r in roots)
                and abs(roots[0] - roots[1]) > 1e-6 * scale)


@pytest.mark.parametrize("gains", [PAPER_SURFACE, DESIGNED_SURFACE,
                                   {"lp": 3.0, "li": 2.0, "ld": 1.0},
                                   {"lp": 2.0, "li": 30.0, "ld": 0.8}],
                         ids=["paper", "designed", "real", "complex"])
def test_condition_verdict_against_numpy_roots(gains):
    a = analyse_surface(**gains)
    roots = _numpy_roots(gains)
    assert a.condition_met == _distinct_and_real(roots)
    np.testing.assert_allclose(a.roots, roots, rtol=TOL, atol=TOL)
    slowest = min(abs(r.real) for r in roots)
    assert a.decay_time_constant == pytest.approx(1.0 / slowest, rel=TOL)
    assert ("MEETS" if a.condition_met else "FAILS") in a.summary()


def test_paper_values_fail_the_condition():
    """The paper's gains (read from the law) give a complex pair: the condition fails."""
    a = analyse_surface(**PAPER_SURFACE)
    roots = _numpy_roots(PAPER_SURFACE)
    assert not _distinct_and_real(roots) and not a.condition_met
    # for a complex pair |r| is the natural frequency and -Re r / |r| the damping ratio
    assert a.omega_n == pytest.approx(abs(roots[0]), rel=TOL)
    assert a.zeta == pytest.approx(-roots[0].real / abs(roots[0]), rel=TOL)
    np.testing.assert_allclose(a.pole_damping, [-r.real / abs(r) for r in roots], rtol=TOL)
    assert a.discriminant < 0.0


@pytest.mark.parametrize("zeta, omega_n, ld", [(1.2, 11.83, 0.5), (3.0, 2.0, 1.0), (1.001, 50.0, 0.1)])
def test_design_meets_the_condition(zeta, omega_n, ld):
    lp, li = design_surface(ld, zeta, omega_n)
    assert lp == pytest.approx(2 * zeta * omega_n * ld, rel=TOL)
    assert li == pytest.approx(omega_n ** 2 * ld, rel=TOL)
    a = analyse_surface(lp, li, ld)
    assert a.condition_met and lp ** 2 > 4 * ld * li
    assert a.zeta == pytest.approx(zeta, rel=1e-9)
    assert a.omega_n == pytest.approx(omega_n, rel=1e-9)
    assert all(abs(r.imag) < 1e-9 and r.real < 0 for r in a.roots)


@pytest.mark.parametrize("zeta", [1.0, 0.5, -1.0, float("nan")])
def test_design_rejects_zeta_not_above_one(zeta):
    with pytest.raises(ValueError, match="zeta"):
        design_surface(0.5, zeta, 10.0)


@pytest.mark.parametrize("kwargs", [{"ld": 0.0}, {"ld": -1.0}, {"lp": float("inf")}, {"li": -2.0}])
def test_bad_gains_are_named(kwargs):
    gains = {"lp": 1.0, "li": 1.0, "ld": 1.0, **kwargs}
    name = next(iter(kwargs))
    with pytest.raises(ValueError, match=name):
        analyse_surface(**gains)


def test_result_is_frozen_and_serialisable():
    a = analyse_surface(3.0, 2.0, 1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.lp = 1.0
    d = a.to_dict()
    assert d["roots"][0] == [-2.0, 0.0] and d["condition_met"] is True


def test_fp_table_tells_not_run_from_none_tolerated():
    from scara_cosim.analysis.linear.fp_stability import StabilityLimit, fp_table

    lim = StabilityLimit("x", None, 169.0, 0.1, 169.56, -0.1, 24, True)
    limits = {"pd": lim, "smcd": lim, "id": lim}
    rows = {r.controller: r for r in fp_table(limits, {"pd": 167.2, "smcd": None},
                                              {"pd": 110.0, "smcd": 163.0, "id": None})}
    assert rows["pd"].time_domain == 167.2 and rows["pd"].time_domain_searched
    assert rows["smcd"].time_domain is None and rows["smcd"].time_domain_searched
    assert rows["id"].time_domain is None and not rows["id"].time_domain_searched
    assert rows["id"].paper is None and rows["smcd"].paper == 163.0
