"""The hypothesis fit: recovering known parameters, conditioning, round numbers, batching of the Jacobian."""

import math

import numpy as np
import pytest

from scara_cosim.analysis.forensics.fit import (PENALTY, Evaluator, fit_hypothesis, log_residuals,
                                    round_significant)
from scara_cosim.analysis.forensics.hypotheses import FreeParameter, Hypothesis
from scara_cosim.analysis.forensics.record import hypothesis_record
from scara_cosim.analysis.forensics.runs import ForensicRun, RunIndexes, run_indexes


def _gain_hypothesis(starts=((40.0, 10.0),), row="id", controller="id", t_end=1.0,
                     bounds=(0.05, 1e4)):
    kp = FreeParameter("kp", *bounds, tuple(s[0] for s in starts))
    kv = FreeParameter("kv", *bounds, tuple(s[1] for s in starts))
    return Hypothesis(row=row, name="test", description="kp, kv free", free=(kp, kv),
                      fixed={}, configure=lambda v: ForensicRun(
                          controller, gains={"kp": v["kp"], "kv": v["kv"]}, t_end=t_end))


def _fake(law):
    """A run function computing four 'indexes' from the gains, for tests of the fit alone."""
    def run(config: ForensicRun) -> RunIndexes:
        g = dict(config.gains)
        return RunIndexes("ok", tuple(float(v) for v in law(g["kp"], g["kv"])))
    return run


def _product_law(kp, kv):
    return kp, kv, kp * kv, kp / kv


def test_fit_recovers_known_gains_and_the_conditioning_of_a_log_linear_law():
    target = _product_law(25.0, 7.0)
    ev = Evaluator(run=_fake(_product_law))
    fit = fit_hypothesis(_gain_hypothesis(), target, ev)
    np.testing.assert_allclose([fit.values["kp"], fit.values["kv"]], [25.0, 7.0], rtol=1e-6)
    assert fit.max_abs_rel_error < 1e-6
    # d log(indexes) / d log(gains) = [[1, 0], [0, 1], [1, 1], [1, -1]]: J^T J = 3 I.
    np.testing.assert_allclose(fit.singular_values, [math.sqrt(3.0)] * 2, rtol=1e-6)
    assert fit.condition == pytest.approx(1.0, rel=1e-6)
    # 25 and 7 are round: both roundings fit as well as the optimum.
    assert [c.values for c in fit.round_checks] == [{"kp": 30.0, "kv": 7.0},
                                                    {"kp": 25.0, "kv": 7.0}]
    record = hypothesis_record(fit, target)
    assert record["round_numbers"] == {"kp": 25.0, "kv": 7.0}
    assert record["round_numbers_fit_as_well"]


def test_a_direction_the_indexes_cannot_see_is_reported_as_singular():
    def law(kp, kv):  # only the product kp * kv matters
        p = kp * kv
        return p, 2.0 * p, p * p, 1.0 / p

    target = law(25.0, 7.0)
    fit = fit_hypothesis(_gain_hypothesis(), target, Evaluator(run=_fake(law)))
    assert fit.max_abs_rel_error < 1e-6
    assert fit.values["kp"] * fit.values["kv"] == pytest.approx(175.0, rel=1e-6)
    assert fit.singular_values[1] < 1e-6 * fit.singular_values[0]
    record = hypothesis_record(fit, target)
    assert record["rank_deficient"] or record["condition"] > 1e6


def test_difference_points_of_the_jacobian_go_to_the_map_as_one_batch():
    batches = []

    def mapper(fn, items):
        batches.append(len(items))
        return [fn(x) for x in items]

    fit_hypothesis(_gain_hypothesis(), _product_law(25.0, 7.0),
                   Evaluator(mapper, run=_fake(_product_law)))
    # Every Jacobian asks for its two difference points together.
    assert batches.count(2) >= 2 and max(batches) == 2


def test_speculative_jacobian_runs_point_and_differences_together():
    batches = []

    def mapper(fn, items):
        batches.append(len(items))
        return [fn(x) for x in items]

    fit_hypothesis(_gain_hypothesis(), _product_law(25.0, 7.0),
                   Evaluator(mapper, run=_fake(_product_law)), speculative=True)
    assert 3 in batches


def test_a_target_outside_the_bounds_ends_at_the_bound():
    hyp = _gain_hypothesis(bounds=(1.0, 20.0), starts=((10.0, 10.0),))
    fit = fit_hypothesis(hyp, _product_law(25.0, 7.0), Evaluator(run=_fake(_product_law)))
    assert fit.values["kp"] == pytest.approx(20.0)
    assert "kp" in hypothesis_record(fit, _product_law(25.0, 7.0))["at_bound"]


def test_several_starts_escape_a_bad_basin():
    # |log kp| enters squared: from kp = 0.1 the slope pushes away from the optimum at 8.
    def law(kp, kv):
        return math.exp((math.log(kp) - math.log(8.0)) ** 2) * kv, kv, kv * 2, kv * 3

    hyp = _gain_hypothesis(starts=((0.1, 1.0), (20.0, 1.0)))
    fit = fit_hypothesis(hyp, law(8.0, 1.0), Evaluator(run=_fake(law)), n_local=2)
    assert fit.values["kp"] == pytest.approx(8.0, rel=1e-3)


def test_a_hypothesis_without_free_parameters_is_one_run():
    runs = []
    hyp = Hypothesis("pd", "fixed", "nothing free", (), {},
                     lambda v: ForensicRun("pd", t_end=1.0))
    fit = fit_hypothesis(hyp, (1.0, 1.0, 1.0, 1.0),
                         Evaluator(run=lambda c: runs.append(c) or RunIndexes("ok", (1, 2, 3, 4))))
    assert len(runs) == 1 and fit.condition is None and fit.singular_values == ()
    np.testing.assert_allclose(fit.rel_error, [0.0, 1.0, 2.0, 3.0])


def test_a_failed_run_gets_the_finite_penalty():
    failed = RunIndexes("diverged", (math.nan,) * 4, "boom")
    np.testing.assert_array_equal(log_residuals(failed, (1, 1, 1, 1)), [PENALTY] * 4)


@pytest.mark.parametrize("value, figures, expected", [
    (24.6, 1, 20.0), (24.6, 2, 25.0), (0.01234, 2, 0.012), (-0.377, 1, -0.4), (0.0, 2, 0.0)])
def test_round_significant(value, figures, expected):
    assert round_significant(value, figures) == expected


def test_fit_recovers_inverse_dynamics_gains_from_indexes_of_our_own_runs():
    """A synthetic target: indexes of a real 1 s run at chosen gains, fitted back."""
    truth = {"kp": 25.0, "kv": 7.0}
    target = run_indexes(ForensicRun("id", gains=truth, t_end=1.0)).values
    fit = fit_hypothesis(_gain_hypothesis(), target, Evaluator())
    np.testing.assert_allclose([fit.values["kp"], fit.values["kv"]], [25.0, 7.0], rtol=2e-3)
    assert fit.max_abs_rel_error < 1e-4
    assert fit.condition < 1e3


def test_fit_recovers_a_sliding_surface_gain_from_our_own_run():
    truth = 5.0
    target = run_indexes(ForensicRun("smcd", gains={"lp": truth}, t_end=1.0)).values
    hyp = Hypothesis("smcd", "lp", "lp free", (FreeParameter("lp", 1e-3, 1e3, (0.1, 14.2)),),
                     {}, lambda v: ForensicRun("smcd", gains={"lp": v["lp"]}, t_end=1.0),
                     local_fits=2)  # as the catalogue's SMCD fits: the landscape has two basins
    fit = fit_hypothesis(hyp, target, Evaluator())
    assert fit.values["lp"] == pytest.approx(truth, rel=2e-3)
    assert fit.max_abs_rel_error < 1e-4


def test_fits_on_two_threads_run_a_shared_configuration_once():
    """Two fits asking for the same configurations at once (the forensics runs its rows'
    fits on threads): each distinct configuration is simulated once, and ``runs`` counts
    it once, however the threads interleave (it counted 32 or 31 runs from run to run)."""
    import threading
    import time

    simulated = []

    def slow_map(run, configs):
        simulated.extend(configs)
        time.sleep(0.2)  # long enough for the other thread to ask meanwhile
        return [run(c) for c in configs]

    ev = Evaluator(slow_map, run=_fake(_product_law))
    configs = [ForensicRun("id", gains={"kp": kp, "kv": 10.0}) for kp in (10.0, 20.0, 30.0)]
    got = {}
    threads = [threading.Thread(target=lambda i=i: got.setdefault(i, ev(configs[i:] + configs)))
               for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(c.gains for c in simulated) == sorted(c.gains for c in configs)
    assert ev.runs == len(configs)
    run = _fake(_product_law)
    assert got == {i: [run(c) for c in configs[i:] + configs] for i in range(2)}
