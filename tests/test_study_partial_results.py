"""A study with one failing controller writes what the others finished: `robustness` beside an FMU that aborts its worker, `analyse` beside a controller that raises."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from scara_cosim.analysis import controller_poles, linearisation_points, time_domain_limits
from scara_cosim.analysis.settings import QUICK_SIZES
from scara_cosim.study import experiment, search_fp

ROOT = Path(__file__).resolve().parents[1]
RAISER = "support.custom_controller_example:RaisesAtHalfASecond"
DIED = (r"the worker process running it died \d+ times \(the controller or the plant ended "
        r"the process; nothing of the run was kept\)")


def _command(*argv, timeout=600):
    return subprocess.run([sys.executable, "-m", "scara_cosim.app.cli", *argv],
                          capture_output=True, text=True, timeout=timeout,
                          env={**os.environ,
                               "PYTHONPATH": f"{ROOT}{os.pathsep}{ROOT / 'tests'}"})


def test_robustness_beside_an_fmu_that_aborts_keeps_pds_search(controller_fmus, tmp_path):
    crash = str(controller_fmus("crash"))  # abort() in its worker process
    out = tmp_path / "out"
    done = _command("robustness", "--quick", "--quiet", "--workers", "2", "--tol", "20",
                    "--controllers", f"pd,{crash}", "--out", str(out))
    assert done.returncode == 1 and "Traceback" not in done.stderr, done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    (line,) = lines
    assert re.fullmatch(f"scara-cosim: the FP search of {re.escape(crash)} failed: {DIED}", line)
    found = json.loads((out / "robustness.json").read_text())
    assert list(found) == ["pd", crash]
    assert found[crash]["status"] == "error" and re.fullmatch(DIED, found[crash]["reason"])
    # pd's entry is the search of pd alone, in this process
    two = experiment(2, quick=True)
    alone = search_fp("pd", t_perturb=two.t_perturb, t_end=two.t_end, tol=20.0).to_dict()
    kept = found["pd"]
    assert kept["status"] == "ok"
    for name in ("fp_tolerated", "fp_failed", "evaluations", "steps_simulated"):
        assert kept[name] == json.loads(json.dumps(alone[name])), name


def test_analyse_beside_a_controller_that_raises_keeps_pds_analysis(fmu_path, tmp_path):
    out = tmp_path / "out"
    done = _command("analyse", "--quick", "--quiet", "--workers", "1",
                    "--controllers", f"pd,{RAISER}", "--out", str(out))
    assert done.returncode == 1 and "Traceback" not in done.stderr
    assert done.stderr.splitlines() == [
        f"scara-cosim: the analysis of {RAISER} failed: ZeroDivisionError: gain schedule "
        "divided by zero"]
    poles = json.loads((out / "poles.json").read_text())
    assert poles["failed"] == {RAISER: "ZeroDivisionError: gain schedule divided by zero"}
    assert list(poles["nominal"]) == ["pd"] and [r["controller"] for r in poles["fp_table"]] == [
        "pd"]
    # pd's poles are those of pd's loop linearised here, alone
    alone = controller_poles("pd", linearisation_points(QUICK_SIZES["n_points"]), fmu=fmu_path)
    assert poles["nominal"]["pd"]["max_real"] == pytest.approx(alone.max_real, rel=1e-12)
    sampled = json.loads((out / "sampled.json").read_text())
    assert [r["controller"] for r in sampled["limit_table"]] == ["pd"]
    assert f"Failed: {RAISER}: its analysis failed" in (out / "analysis.md").read_text()


def test_a_search_that_did_not_end_gives_the_analysis_no_time_domain_limit():
    """robustness.json's entry for a lost search is no "fails at FP = 1" in analyse's table."""
    lost = {"controller": "x.fmu", "status": "error", "reason": "the worker process died"}
    found = time_domain_limits({"pd": {"fp_tolerated": 143.4, "status": "ok"}, "x.fmu": lost,
                                "smcd": {"fp_tolerated": None}})
    assert found == {"pd": 143.4, "smcd": None}


def test_the_fp_limits_are_read_from_the_robustness_json_beside_the_analysis(tmp_path):
    """analyse without --robustness reads the folder's robustness.json, as the robustness
    command writes it; results given by the caller win over the file."""
    from scara_cosim.analysis.poles.survey import read_fp_limits

    assert read_fp_limits(tmp_path) is None  # no file, no results
    lost = {"controller": "x.fmu", "status": "error", "reason": "the worker process died"}
    (tmp_path / "robustness.json").write_text(json.dumps(
        {"pd": {"fp_tolerated": 143.4, "status": "ok"}, "x.fmu": lost,
         "smcd": {"fp_tolerated": None, "status": "ok"}}))
    assert read_fp_limits(tmp_path) == {"pd": 143.4, "smcd": None}
    assert read_fp_limits(tmp_path, {"id": {"fp_tolerated": 2.5}}) == {"id": 2.5}
