"""scara_cosim.load_results: every kind of result folder read back, checked against the files and the gains the commands were given."""

import json
import shutil

import pandas as pd
import pytest

import scara_cosim
from scara_cosim.app.cli import main
from scara_cosim.app.results import ResultsError
from scara_cosim.control.joint_space import PAPER_PD_GAINS, PAPER_PDG_GAINS

__all__ = []


def _pairs(gains):
    """The paper's gains as result files record them: every gain a (joint 1, joint 2) pair."""
    return {k: tuple(float(x) for x in (v if isinstance(v, (tuple, list)) else (v, v)))
            for k, v in gains.items()}


def test_a_reproduction_reads_back_with_the_papers_gains(quick_reproduction):
    out = quick_reproduction
    res = scara_cosim.load_results(out)
    assert res.kind == "reproduce"
    table1 = json.loads((out / "table1.json").read_text())
    assert list(res.experiment1) == list(table1)
    pd_run = res.experiment1["pd"]
    # the gains every result file now records are the paper's printed ones
    assert pd_run.gains == _pairs(PAPER_PD_GAINS)
    assert res.experiment2["pdg"].gains == _pairs(PAPER_PDG_GAINS)
    assert res.searches["pd"].gains == _pairs(PAPER_PD_GAINS)
    assert pd_run.index("ise", "x") == table1["pd"]["ise"]["x"]
    # the signal log is the CSV, and it covers the run: its last time is the duration
    assert pd_run.log["time"].iloc[-1] == pytest.approx(table1["pd"]["duration"], abs=0.011)
    exp2 = res.experiment2["smcd"]
    assert exp2.plant["fp"] == json.loads((out / "experiment2.json").read_text())["smcd"]["fp"]
    probe = res.probes["pdg-smooth-friction"]
    assert probe.plant["friction_eps"] > 0 and probe.log is None
    searches = json.loads((out / "robustness.json").read_text())
    assert {k: s.fp_tolerated for k, s in res.searches.items()} == {
        k: s.get("fp_tolerated") for k, s in searches.items()}
    assert len(res.searches["pd"].evaluations) == len(searches["pd"]["evaluations"])


def test_the_analysis_sweep_and_forensics_of_a_reproduction(quick_reproduction):
    out = quick_reproduction
    res = scara_cosim.load_results(out)
    poles = json.loads((out / "poles.json").read_text())
    first = poles["nominal"]["pd"]["poles"][0][0]
    assert res.analysis.nominal_poles["pd"][0][0] == complex(first[0], first[1])
    assert list(res.analysis.fp_table["controller"]) == [r["controller"] for r in poles["fp_table"]]
    # the sweep's rows are the Parquet table, read here by pandas on its own
    rows = pd.read_parquet(out / "uncertainty" / "runs")
    assert sorted(res.sweep.rows["run_id"]) == sorted(rows["run_id"])
    alone = scara_cosim.load_results(out / "uncertainty")
    assert alone.kind == "sweep" and len(alone.sweep.rows) == len(rows)
    assert res.forensics is not None and "rows" in res.forensics


def test_a_changed_gain_and_a_tuning_read_back(tuned_reproduction):
    """The reproduction ran with ``--gain pd:kp=60``: its files say so, for the runs and
    the FP search alike; the tuning's trials are a table of its gains."""
    res = scara_cosim.load_results(tuned_reproduction.out)
    assert res.experiment1["pd"].gains["kp"] == (60.0, 60.0)
    assert res.experiment2["pd"].gains["kp"] == (60.0, 60.0)
    assert res.searches["pd"].gains["kp"] == (60.0, 60.0)
    tune = scara_cosim.load_results(tuned_reproduction.tuned)
    data = json.loads((tuned_reproduction.tuned / "tune.json").read_text())
    trials = tune.tuning.controllers["pd"].trials
    assert tune.kind == "tune" and len(trials) == 2
    assert list(trials["kp"]) == [t["gains"]["kp"] for t in data["controllers"]["pd"]["trials"]]
    assert trials["kp"].between(10.0, 400.0).all()  # the spec's range


def test_a_run_json_with_its_csv(tmp_path):
    json_path, csv_path = tmp_path / "run.json", tmp_path / "run.csv"
    assert main(["run", "--controller", "pd", "--t-end", "0.5", "--gain", "kp=50",
                 "--plant", "FP=2", "--plant", "fc1=0", "--json", str(json_path),
                 "--csv", str(csv_path)]) == 0
    res = scara_cosim.load_results(json_path)
    run = res.runs["pd"]
    assert res.kind == "run" and run.gains["kp"] == (50.0, 50.0)
    assert run.plant == {"fp": 2.0, "t_perturb": 0.0, "fc1": 0.0}
    assert len(run.log) == 501  # every sample of 0.5 s at 1 ms, t = 0 included


@pytest.mark.parametrize("damage, expected", [
    (lambda p: p.write_text('{"pd": {"controller": "pd", '), "not JSON"),
    (lambda p: p.write_text('{"pd": {"controller": "pd", "t_end": 1, "dt": 0.001}}'),
     "entry 'pd' is not a run result (no 'status')"),
    (lambda p: p.write_text('[1, 2]'), "the file is a list, not an object"),
    (lambda p: p.write_text('{"pd": {"controller": "pd", "status": "ok", "t_end": 1, '
                            '"dt": 0.001, "ise": "big"}}'), "ise is 'big', not a number"),
], ids=["truncated", "no-status", "not-an-object", "index-not-a-number"])
def test_a_damaged_file_is_named_with_what_is_wrong(tmp_path, damage, expected):
    damage(tmp_path / "table1.json")
    with pytest.raises(ResultsError) as info:
        scara_cosim.load_results(tmp_path)
    assert str(info.value).startswith(f"{tmp_path / 'table1.json'}: ") and expected in str(info.value)


def test_a_folder_of_no_known_kind_and_a_missing_path(tmp_path):
    (tmp_path / "notes.json").write_text("{}")
    with pytest.raises(ResultsError, match="no result of scara-cosim here"):
        scara_cosim.load_results(tmp_path)
    with pytest.raises(ResultsError, match="not a result file"):
        scara_cosim.load_results(tmp_path / "notes.json")
    with pytest.raises(ResultsError, match="no such file or folder"):
        scara_cosim.load_results(tmp_path / "gone")


def test_an_interrupted_reproduction_is_one_by_its_record(quick_reproduction, tmp_path):
    """Before its report is written, a reproduction's folder says what it is in its record."""
    shutil.copy(quick_reproduction / "table1.json", tmp_path)
    assert scara_cosim.load_results(tmp_path).kind == "experiment"
    (tmp_path / ".scara-cosim.json").write_text('{"reproduce": {"complete": false}}')
    assert scara_cosim.load_results(tmp_path).kind == "reproduce"


def test_a_damaged_signal_log_is_named(quick_reproduction, tmp_path):
    shutil.copy(quick_reproduction / "table1.json", tmp_path)
    (tmp_path / "experiment1_pd.csv").write_text("time,q1\n0,1\n")
    with pytest.raises(ResultsError, match=r"experiment1_pd\.csv: not a signal log \(no column x"):
        scara_cosim.load_results(tmp_path)
