"""The checks of the predicted limits (scara_cosim.analysis.sampled.checks, scara_cosim.analysis.sampled.section): the grids, the observed bracket, and each reason given with its number."""

import math

import pytest

from scara_cosim.analysis.sampled.checks import (CEILING_FRACTIONS, DT_FACTORS, FP_FACTORS, Observation,
                                   dt_grid, fp_grid, observed_limit)
from scara_cosim.analysis.sampled.section import explain


def observation(value, tolerated, *, radius=0.99, mean_growth=-1.0, surface=None, why=""):
    return Observation(value=value, tolerated=tolerated, why=why, max_error=0.02,
                       status="ok", radius=radius, unstable_points=3 if radius >= 1 else 0,
                       mean_growth=mean_growth, velocity_reversals=12, steps=1000,
                       surface_over_beta=surface)


def test_the_grids_lie_across_the_predicted_limits():
    assert dt_grid(0.2, 2.0) == tuple(0.2 * f for f in DT_FACTORS)
    assert dt_grid(None, 2.0) == (0.5, 1.0, 2.0)
    assert min(DT_FACTORS) < 1.0 < max(DT_FACTORS) and min(FP_FACTORS) < 1.0 < max(FP_FACTORS)
    assert fp_grid(100.0, 120.0) == (80.0, 95.0, 105.0)   # 125 is past the ceiling
    assert fp_grid(1.0, 120.0) == (1.0, 1.05, 1.25)       # never lighter than nominal
    assert fp_grid(None, 150.0) == tuple(150.0 * f for f in CEILING_FRACTIONS)


def test_the_observed_bracket_is_the_last_tolerated_before_the_first_failure():
    limit = observed_limit([observation(3.0, False), observation(1.0, True),
                            observation(2.0, True), observation(4.0, True)])
    assert [o.value for o in limit.runs] == [1.0, 2.0, 3.0, 4.0]
    assert (limit.tolerated, limit.failed) == (2.0, 3.0)
    assert observed_limit([observation(1.0, False)]).tolerated is None
    assert observed_limit([observation(1.0, True)]).failed is None


def test_a_prediction_inside_the_bracket_needs_no_reason():
    limit = observed_limit([observation(0.9, True), observation(1.1, False, radius=1.01)])
    assert explain("dt", 1.0, limit, 0.001, 130.0, " s") == []


def test_a_run_that_outlives_its_unstable_linear_loop_is_explained_with_numbers():
    common = [observation(0.5, True), observation(2.0, False, radius=1.5)]
    averaged = observed_limit(common + [observation(1.2, True, radius=1.01, mean_growth=-0.3)])
    [reason] = explain("dt", 1.0, averaged, 0.001, 130.0, " s")
    decades = 130.0 / 1.2 * math.log10(1.01)
    assert f"{decades:.1f} decades of growth" in reason
    assert "the frozen loops decay at 0.3 1/s" in reason
    saturated = observed_limit(common + [observation(1.2, True, radius=1.01, mean_growth=0.2,
                                                     surface=4.0)])
    [reason] = explain("dt", 1.0, saturated, 0.001, 130.0, " s")
    assert "the median |s| is 4 beta, where its slope is 0.04 of the slope at s = 0" in reason
    friction = observed_limit(common + [observation(1.2, True, radius=1.01, mean_growth=0.2)])
    [reason] = explain("dt", 1.0, friction, 0.001, 130.0, " s")
    assert "(12 velocity reversals on the busier joint in the second half, each one switching" \
        " the Coulomb friction the linearisation leaves out)" in reason


@pytest.mark.parametrize("radius, fragment", [
    (1.0 - 1e-5, "by 0.65 e-folds over the 65 s the error is judged on: stable, but too "
                 "lightly damped"),
    (0.99, f"decaying by {65.0 * abs(math.log(0.99)) / 0.001:.3g} e-folds over the judged "
           "half: the error comes from"),
])
def test_a_run_that_fails_while_its_loop_is_stable_is_explained_with_numbers(radius, fragment):
    limit = observed_limit([observation(50.0, True),
                            observation(100.0, False, radius=radius, why="error norm 0.2 m")])
    [reason] = explain("FP", 150.0, limit, 0.001, 130.0)
    assert reason.startswith("at FP = 100 the run fails (error norm 0.2 m) while the sampled "
                             "loop is stable")
    assert fragment in reason


def test_the_counterfactual_run_removes_coulomb_friction_from_plant_and_model():
    import dataclasses

    from scara_cosim.analysis.sampled.checks import CheckRun, without_coulomb
    from scara_cosim.model import nominal_parameters
    from scara_cosim.study import study_specs

    pdg, pd = study_specs(["pdg", "pd"])
    for spec in (pdg, pd):
        run = without_coulomb(CheckRun(spec=spec, quantity="dt", value=0.3, t_end=13.0,
                                           dt=0.3, fp=1.0, points=()))
        assert run.overrides == (("fc1", 0.0), ("fc2", 0.0))
        assert run.spec.controller == spec.controller
    model = dict(without_coulomb(CheckRun(spec=pdg, quantity="dt", value=0.3, t_end=13.0,
                                                 dt=0.3, fp=1.0, points=())).spec.gains)
    assert (model["params"].fc1, model["params"].fc2) == (0.0, 0.0)
    nominal = nominal_parameters()
    assert dataclasses.replace(model["params"], fc1=nominal.fc1, fc2=nominal.fc2) == nominal
    assert "params" not in dict(without_coulomb(CheckRun(
        spec=pd, quantity="dt", value=0.3, t_end=13.0, dt=0.3, fp=1.0,
        points=())).spec.gains)   # PD has no model


@pytest.mark.parametrize("tolerated, fragment", [
    (False, "without Coulomb friction (fc1 = fc2 = 0 in the plant, and in the law's model) "
            "the same run fails (run diverged): friction bounds the oscillation (12 velocity "
            "reversals"),
    (True, "it also tracks without Coulomb friction (largest error 0.02 m), so what bounds "
           "it is not friction"),
])
def test_the_run_without_friction_decides_whether_friction_bounds_it(tolerated, fragment):
    outlived = observation(1.2, True, radius=1.01, mean_growth=0.2)
    limit = observed_limit([observation(0.5, True), outlived,
                            observation(2.0, False, radius=1.5)])
    frictionless = observation(1.2, tolerated, radius=1.01, mean_growth=0.2,
                               why="" if tolerated else "run diverged")
    [reason] = explain("dt", 1.0, limit, 0.001, 130.0, " s", frictionless)
    assert fragment in reason
