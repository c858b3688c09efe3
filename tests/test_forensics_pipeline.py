"""forensics.json: the schema of the issue, the rows, the FP-criterion scan."""

import json
import math

import numpy as np
import pytest

from scara_cosim.analysis.forensics.catalogue import ROWS, row_hypotheses
from scara_cosim.analysis.forensics.choices import Setting
from scara_cosim.analysis.forensics.fit_all import QUICK, parse_rows, run_forensics, write_forensics
from scara_cosim.analysis.forensics.runs import ForensicRun, RunIndexes, run_indexes
from scara_cosim.analysis.forensics.thresholds import (BIN, Criterion, FpScan, PerturbedRun, bound_interval,
                                           judge_criteria, scan_fp)
from scara_cosim.control.registry import make_controller
from scara_cosim.sim.master import simulate
from scara_cosim.study.paper import paper_row

SCHEMA = {"row", "name", "description", "free", "fixed", "n_free", "ours", "paper",
          "rel_error", "max_abs_rel_error", "condition", "round_numbers"}


def _fake_mapper(fn, configs):
    """Indexes that depend smoothly on every number of a configuration: no simulation."""
    out = []
    for c in configs:
        numbers = [v for _, v in c.gains + c.model + c.plant if isinstance(v, float)]
        numbers += list(c.q0) + [c.dt, 1.0 if c.loop == "continuous" else 0.0]
        scale = math.exp(0.01 * sum(math.log1p(abs(v)) for v in numbers))
        paper = paper_row(c.controller.split("-")[0])
        out.append(RunIndexes("ok", tuple(scale * paper[k][a] for k, a in
                                          (("ise", "x"), ("ise", "y"), ("itse", "x"),
                                           ("itse", "y")))))
    return out


def _nested_floats(d):
    return set(d) == {"ise", "itse"} and all(
        set(d[k]) == {"x", "y"} and all(isinstance(d[k][a], float) for a in "xy") for k in d)


def test_forensics_json_has_the_schema_of_the_issue(tmp_path):
    data = run_forensics(list(ROWS), mapper=_fake_mapper, settings=QUICK, thresholds=False)
    path = write_forensics(tmp_path, data)
    loaded = json.loads(path.read_text())
    assert {h["row"] for h in loaded["hypotheses"]} == {"pd", "pdg", "id", "smcd"}
    for h in loaded["hypotheses"]:
        assert SCHEMA <= set(h), h["name"]
        assert isinstance(h["name"], str) and isinstance(h["description"], str) and h["description"]
        assert h["n_free"] == len(h["free"]) and all(isinstance(v, float) for v in h["free"].values())
        assert isinstance(h["fixed"], dict) and h["fixed"]
        for key in ("ours", "paper", "rel_error"):
            assert _nested_floats(h[key]), (h["name"], key)
        assert h["paper"] == paper_row(h["row"])
        rel = [h["rel_error"][k][a] for k in ("ise", "itse") for a in "xy"]
        assert h["max_abs_rel_error"] == pytest.approx(max(abs(v) for v in rel))
        ours = [h["ours"][k][a] / h["paper"][k][a] - 1 for k in ("ise", "itse") for a in "xy"]
        np.testing.assert_allclose(rel, ours, rtol=1e-12, atol=1e-15)
        if h["n_free"]:
            # the fake indexes see only a sum of logs: singular when two values are free
            assert (isinstance(h["condition"], float) and h["condition"] >= 1.0) or (
                h["condition"] is None and h["rank_deficient"])
            assert set(h["round_numbers"]) == set(h["free"])
        else:
            assert h["condition"] is None and h["round_numbers"] == {}
    names = [h["name"] for h in loaded["hypotheses"]]
    assert len(names) == len(set(names))
    for row, summary in loaded["rows"].items():
        best = next(h for h in loaded["hypotheses"] if h["name"] == summary["best"])
        assert best["row"] == row and best["n_free"] < 4


@pytest.mark.parametrize("text, bad", [("pd,xyz", "xyz"), ("PD", "PD"), ("pd,,smc", "smc")])
def test_bad_rows_are_named(text, bad):
    with pytest.raises(ValueError, match=f"row '{bad}' is not one of id, pd, pdg, smcd"):
        parse_rows(text)


def test_rows_keep_their_order_without_repeats():
    assert parse_rows("smcd, pd,smcd") == ("smcd", "pd")
    with pytest.raises(ValueError, match="no rows"):
        parse_rows(" , ")


def test_every_hypothesis_builds_a_valid_run():
    for row in ROWS:
        for hyp in row_hypotheses(row, Setting(t_end=1.0)):
            for start in hyp.start_points():
                cfg = hyp.config(start)
                assert isinstance(cfg, ForensicRun) and cfg.t_end == 1.0
                cfg.build_controller()  # bad gains or model fields would raise here


def test_a_short_real_pipeline_reports_the_runs_it_made():
    data = run_forensics(["pdg"], settings=QUICK, t_end=0.3, thresholds=False)
    recs = {h["name"]: h for h in data["hypotheses"]}
    printed = run_indexes(ForensicRun("pdg", t_end=0.3))
    assert recs["pdg-as-printed"]["ours"] == printed.as_nested()
    assert all(h["status"] == "ok" for h in recs.values())
    assert data["runs"] >= len(recs)


def _runs(metric_of_fp):
    return [PerturbedRun(fp, "ok", None, np.array([metric_of_fp(fp)])) for fp in
            (1.0, 50.0, 99.5, 100.5, 150.0)]


def test_bound_interval_of_a_monotone_metric():
    crit = Criterion("peak", 0.0, None, "")
    lo, hi = bound_interval(_runs(lambda fp: fp / 1000.0), 100.0, crit, span=BIN, delta=0.5)
    assert (lo, hi) == (0.0995, 0.1005)


def test_one_criterion_explains_all_rows_only_when_their_intervals_meet():
    crit_runs = {"pd": _runs(lambda fp: fp / 1000.0),  # needs b in (0.0995, 0.1005]
                 "id": _runs(lambda fp: fp / 1000.0)}
    paper = {"pd": 100.0, "id": 100.0}
    assert "peak" in judge_criteria(crit_runs, span=BIN, paper=paper)["explained_by"]
    crit_runs["id"] = _runs(lambda fp: fp / 500.0)  # needs b in (0.199, 0.201]
    out = judge_criteria(crit_runs, span=BIN, paper=paper)
    assert "peak" not in out["explained_by"]
    peak = next(c for c in out["criteria"] if c["name"] == "peak")
    assert peak["common"]["0.5"] is None and peak["rows"]["id"]["0.5"] == [0.199, 0.201]


def test_scan_keeps_the_error_of_the_second_half():
    cfg = ForensicRun("pd", t_end=2.0)
    runs = scan_fp(FpScan("t", cfg, (1.0, 40.0), t_perturb=1.0, t_end=2.0))
    plain = simulate(make_controller("pd"), 2.0).log
    after = plain.t >= 1.0
    # FP = 1 is the unperturbed run: same peak error after t = 1 s.
    assert runs[0].status == "ok"
    assert runs[0].bins.max() == pytest.approx(plain.error_norm[after].max(), rel=1e-12)
    assert runs[0].bins.size == round(1.0 / BIN) + 1
    assert abs(runs[1].bins[-1] - runs[0].bins[-1]) > 1e-3  # FP = 40 changes the tail


def _data_with_best(err, n_free=1):
    data = run_forensics(["pd"], mapper=_fake_mapper, settings=QUICK, thresholds=False)
    best = data["rows"]["pd"]["best"]
    rec = next(h for h in data["hypotheses"] if h["name"] == best)
    rec.update(max_abs_rel_error=err, n_free=n_free, free={"eps": 0.00123} if n_free else {})
    return data


@pytest.mark.parametrize("err, words", [(0.01, "most likely ran"), (0.1, "best explanation found"),
                                        (2.0, "no hypothesis tried explains")])
def test_the_row_sentence_follows_the_error(err, words):
    from scara_cosim.analysis.forensics.verdict import row_sentence

    sentence = row_sentence("pd", _data_with_best(err))
    assert sentence.startswith("PD: ") and words in sentence
    assert "eps = 0.00123" in sentence and "1 free" in sentence


def test_the_report_section_and_its_figure(tmp_path):
    from scara_cosim.analysis.forensics.blocks import forensics_blocks
    from scara_cosim.analysis.forensics.residual_figure import plot_residuals
    from scara_cosim.report.document import Table, to_markdown

    data = run_forensics(list(ROWS), mapper=_fake_mapper, settings=QUICK, thresholds=False)
    png = plot_residuals(data, tmp_path / "residuals.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    blocks = forensics_blocks(data, png)
    text = to_markdown(blocks)
    assert text.startswith("## Reading the paper's numbers")
    for label in ("### PD\n", "### PD+G\n", "### Inverse dynamics\n", "### SMCD\n"):
        assert label in text
    tables = [b for b in blocks if isinstance(b, Table)]
    # Every row table starts with the paper's values, then the best hypothesis in bold.
    for table, row in zip(tables, ("pd", "pdg", "id", "smcd")):
        paper = paper_row(row)
        assert table.rows[0][3:7] == tuple(f"{paper[k][a]:.4g}" for k, a in
                                           (("ise", "x"), ("ise", "y"), ("itse", "x"), ("itse", "y")))
        assert any(r[0] == f"**{data['rows'][row]['best']}**" for r in table.rows)


def test_the_smcd_law_does_not_change_when_its_five_values_scale_together():
    """Why the SMCD fits free at most four of lp, li, ld, delta, beta."""
    g = {k: v[0] for k, v in make_controller("smcd").gains().items()}
    a = run_indexes(ForensicRun("smcd", gains=g, t_end=0.5))
    b = run_indexes(ForensicRun("smcd", gains={k: 3.0 * v for k, v in g.items()}, t_end=0.5))
    np.testing.assert_allclose(b.values, a.values, rtol=1e-9)
    c = run_indexes(ForensicRun("smcd", gains=dict(g, beta=3.0 * g["beta"]), t_end=0.5))
    assert abs(c.values[0] / a.values[0] - 1.0) > 1e-6  # beta alone does change it


def test_the_docs_page_lists_every_row_specific_hypothesis():
    import re
    from pathlib import Path

    page = (Path(__file__).resolve().parent.parent / "docs" / "forensics.md").read_text()
    table = re.search(r"<!-- hypotheses:begin -->\n(.*?)<!-- hypotheses:end -->", page, re.S)
    listed = set(re.findall(r"^\| `([^`]+)`", table.group(1), re.M))
    common = ("as-printed", "continuous", "rectangle-sums", "c21-skew", "friction-viscous",
              "friction-none", "friction-smooth")
    names = {h.name for row in ROWS for h in row_hypotheses(row, Setting())}
    specific = {n for n in names if n.split("-", 1)[1] not in common}
    shown = {n if not n.startswith("smcd-swapped-") else "smcd-swapped-..." for n in specific}
    assert shown == listed


def test_a_row_failing_below_its_paper_value_has_no_bound():
    runs = _runs(lambda fp: fp / 1000.0)
    runs[0] = PerturbedRun(1.0, "diverged", 0.5, np.array([0.3]))
    crit = Criterion("peak", 0.0, None, "")
    lo, hi = bound_interval(runs, 100.0, crit, span=BIN, delta=0.5)
    assert lo == math.inf and not lo < hi
    out = judge_criteria({"pd": runs}, span=BIN, paper={"pd": 100.0})
    assert out["explained_by"] == [] and out["criteria"][0]["rows"]["pd"]["0.5"][0] is None


def _rec(name, err):
    return {"name": name, "row": name.split("-")[0], "max_abs_rel_error": err}


def test_the_friction_law_that_fits_every_informative_row():
    from scara_cosim.analysis.forensics.consistency import friction_table
    from scara_cosim.analysis.forensics.verdict import friction_sentence

    records = [_rec("pd-as-printed", 0.06), _rec("pd-friction-smooth", 0.06),
               _rec("pd-friction-none", 0.74), _rec("pd-friction-viscous", 0.72),
               _rec("pdg-as-printed", 0.77), _rec("pdg-friction-smooth", 0.001),
               _rec("pdg-friction-none", 0.0008), _rec("pdg-friction-viscous", 0.18),
               # a row no law brings near says nothing about the plant
               _rec("id-as-printed", 0.98), _rec("id-friction-smooth", 0.99),
               _rec("id-friction-none", 0.99), _rec("id-friction-viscous", 0.99)]
    table = friction_table(records)
    assert table["smooth"]["worst"] == 0.99 and table["smooth"]["rows"]["pdg"] == 0.001
    sentence = friction_sentence({"consistency": {"friction": table}})
    assert "smooth is the one that fits PD and PD+G together (worst of them 6.0%" in sentence


@pytest.mark.parametrize("kind, eps", [("sign", None), ("smooth", 1e-3), ("smooth", 0.2),
                                       ("viscous", None), ("none", None)])
def test_the_friction_law_is_read_back_from_the_plant_values(kind, eps):
    from scara_cosim.analysis.forensics.choices import friction_law_of, friction_values

    assert friction_law_of(friction_values(kind, eps)) == kind


def _cand(name, err, n_free, law):
    return {"name": name, "row": "pdg", "max_abs_rel_error": err, "n_free": n_free,
            "explanation_candidate": True, "plant_friction_law": law}


def test_among_equal_explanations_the_one_plant_s_friction_wins():
    from scara_cosim.analysis.forensics.record import best_of_row, row_summary

    records = [_cand("pdg-friction-none", 0.0008, 0, "none"),
               _cand("pdg-friction-smooth", 0.0009, 0, "smooth"),
               _cand("pdg-friction-smooth-fit", 0.0007, 1, "smooth"),
               _cand("pdg-as-printed", 0.77, 0, "sign")]
    assert best_of_row(records)["name"] == "pdg-friction-none"
    assert best_of_row(records, "smooth")["name"] == "pdg-friction-smooth"
    # fewer free parameters still come first, and the band is not widened
    assert best_of_row(records, "sign")["name"] == "pdg-friction-none"
    summary = row_summary(records, "smooth")["pdg"]
    assert summary["best"] == "pdg-friction-smooth" and summary["as_good"] == ["pdg-friction-none"]
