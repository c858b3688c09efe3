"""Experiment 1 reproduction: the PD row of Table 1 within 6 %, and the ranking of the controllers."""

import re
from pathlib import Path

import pytest

from scara_cosim.study.experiments import run_experiment
from scara_cosim.study.paper import PAPER_TABLE1

__all__ = []

#: From rest at q = (0, 0) (docs/experiments.md) the full run's PD row is within 6 % of the
#: paper's (ISE x is the farthest, -5.9 %): the tolerance the test states is the one it uses.
PD_TOLERANCE = 0.06


def test_the_stated_pd_tolerance_is_the_one_asserted():
    """Every "within N %" of this module (docstring, comments, test names) is PD_TOLERANCE."""
    source = Path(__file__).read_text(encoding="utf-8")
    stated = re.findall(r"within[ _](\d+(?:\.\d+)?)[ _]?(?:%|percent)", source)
    assert len(stated) >= 3
    assert all(float(n) == pytest.approx(100 * PD_TOLERANCE) for n in stated), stated


@pytest.fixture(scope="module")
def table1():
    # in this process: the runs do not depend on the workers (tests/test_sweep_engine.py),
    # and the suite's two processes already keep both cores busy
    return run_experiment(1, ("pd", "pdg", "id", "smcd"), workers=1)


def test_pd_row_within_6_percent(table1):
    res = table1["pd"]
    assert res.status == "ok"
    m = res.metrics
    ours = {"ise": (m.ise_x, m.ise_y), "itse": (m.itse_x, m.itse_y)}
    for index, paper in PAPER_TABLE1["pd"].items():
        for axis, o, p in zip("xy", ours[index], paper):
            print(f"PD {index} {axis}: ours {o:.5g} paper {p:.5g} ({100 * (o / p - 1):+.1f} %)")
            assert o == pytest.approx(p, rel=PD_TOLERANCE)


def test_every_controller_completes_the_130_s(table1):
    for name, res in table1.items():
        assert res.status == "ok", (name, res.reason)
        assert res.log.t[-1] == pytest.approx(130.0)


def test_observed_ranking(table1):
    """Ranking by ISE_x + ISE_y as we observe it (not the paper's, whose SMCD is best).

    The paper's SMCD gains violate its own condition lp^2 > 4 ld li (0.01 < 140): the
    error on the surface is a 0.85 %-damped 11.8 rad/s oscillation with a 10 s time
    constant, so from the 0.447 m initial offset the SMCD accumulates the largest ISE.
    """
    score = {n: r.metrics.ise_x + r.metrics.ise_y for n, r in table1.items()}
    ranking = sorted(score, key=score.get)
    print("ranking (best first):", ranking, {n: round(v, 5) for n, v in score.items()})
    assert ranking == ["id", "pd", "pdg", "smcd"]
    # The model-based ID beats both PDs clearly, and PD+G's friction feed-forward alone
    # does not improve on the PD's ISE with the paper's gains.
    assert score["id"] < 0.5 * score["pd"]
