"""The FP search as `robustness` reports it: a controller's own failure before the perturbation, and the steps it counts against the FMU's own count."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from scara_cosim.sim import FmuController, simulate
from scara_cosim.sim.fmu_controller import controller_for_run
from scara_cosim.study import experiment, search_fp
from support.counting_fmu import COUNT_FILE_VARIABLE, counting_fmu, read_counts

ROOT = Path(__file__).resolve().parents[1]
QUICK2 = experiment(2, quick=True)
RAISER = "support.custom_controller_example:RaisesAtHalfASecond"
NAN = "support.custom_controller_example:NaNAfterAQuarter"


def _robustness(tmp_path, *flags, env=None):
    """`scara-cosim robustness --quick` in one process; (exit code, stderr, robustness.json)."""
    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, "-m", "scara_cosim.app.cli", "robustness", "--quick", "--workers", "1",
         "--quiet", "--out", str(out), *flags], capture_output=True, text=True, timeout=300,
        env={**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{ROOT / 'tests'}", **(env or {})})
    path = out / "robustness.json"
    return done.returncode, done.stderr, json.loads(path.read_text()) if path.exists() else None


def _judged_as_experiment_1_runs_it(controller, gains=None):
    """What the run itself says (status, t_fail, reason): the independent truth."""
    law = (FmuController(controller, gains) if str(controller).endswith(".fmu")
           else controller_for_run(controller, gains or {}))
    res = simulate(law, 1.0)
    return res.status, res.t_fail, res.reason


@pytest.mark.parametrize("gain", ["fail_at", "nan_at"])
def test_a_controller_fmu_failing_before_the_perturbation_is_reported_as_it_failed(
        controller_fmus, tmp_path, gain):
    fmu = str(controller_fmus("feedthrough"))
    code, err, found = _robustness(tmp_path, "--controllers", fmu, "--gain", f"{fmu}:{gain}=0.5")
    status, t_fail, reason = _judged_as_experiment_1_runs_it(fmu, {gain: 0.5})
    (only,) = found[fmu]["evaluations"]
    assert (only["status"], only["t_fail"]) == (status, t_fail)
    what = "failed" if status == "error" else "diverged"
    assert only["why"] == f"run {what} at t={t_fail}: {reason}"
    assert (found[fmu]["fp_tolerated"], found[fmu]["fp_failed"]) == (None, 1.0)
    if status == "error":  # the controller's own error is a failure of the command
        assert code == 1
        assert err.splitlines() == [f"scara-cosim: the FP search of {fmu}: {only['why']}"]
    else:  # a non-finite torque is a diverged run, a result
        assert (code, err) == (0, "")


def test_a_python_controller_that_raises_or_returns_nan_is_reported_as_it_failed(tmp_path):
    code, err, found = _robustness(tmp_path, "--controllers", f"{RAISER},{NAN}")
    for name in (RAISER, NAN):
        status, t_fail, reason = _judged_as_experiment_1_runs_it(name)
        (only,) = found[name]["evaluations"]
        what = "failed" if status == "error" else "diverged"
        assert (only["status"], only["t_fail"], only["why"]) == (
            status, t_fail, f"run {what} at t={t_fail}: {reason}")
    assert "tracking error" not in json.dumps(found)
    assert code == 1 and "Traceback" not in err
    assert err.splitlines() == [f"scara-cosim: the FP search of {RAISER}: run failed at t=0.5: "
                                "the controller raised ZeroDivisionError: gain schedule "
                                "divided by zero"]


@pytest.fixture(scope="module")
def counting_plant(fmu_path, tmp_path_factory):
    """The plant FMU with a binary that counts its doStep calls."""
    return counting_fmu(fmu_path, tmp_path_factory.mktemp("counting"))


def test_steps_simulated_is_the_fmus_own_count_with_and_without_snapshots(
        controller_fmus, counting_plant, tmp_path):
    searches = {}
    for variant in ("feedthrough", "nostate"):  # snapshots at t_perturb; every run from 0
        fmu = str(controller_fmus(variant))
        count = tmp_path / f"{variant}.count"
        plant = {"SCARA_COSIM_FMU": str(counting_plant), COUNT_FILE_VARIABLE: str(count)}
        code, err, found = _robustness(tmp_path / variant, "--controllers", fmu, "--tol", "20",
                                       env=plant)
        assert (code, err) == (0, "")
        searches[variant] = search = found[fmu]
        do_steps, initialisations = read_counts(count)
        assert search["steps_simulated"] == do_steps
        runs = len(search["evaluations"])
        assert initialisations == (1 if variant == "feedthrough" else 1 + runs)
    snap, again = searches["feedthrough"], searches["nostate"]
    # the same candidates and verdicts either way; the snapshot saves the first halves
    assert snap["evaluations"] == again["evaluations"]
    k = int(round(QUICK2.t_perturb / 1e-3))
    assert again["steps_simulated"] - snap["steps_simulated"] == k * len(snap["evaluations"])
    assert snap["steps_saved"] == k * (len(snap["evaluations"]) - 1)


def test_a_candidate_above_the_ceiling_of_the_pose_is_judged_alike_on_both_paths(
        controller_fmus):
    """FP beyond where M stays positive definite at t_perturb: the step that ends at
    t_perturb is made at FP = 1 on both paths, so both log the sample at t_perturb."""
    found = {v: search_fp(str(controller_fmus(v)), t_perturb=QUICK2.t_perturb,
                          t_end=QUICK2.t_end, fp_max=400.0, coarse=2, tol=100.0)
             for v in ("feedthrough", "nostate")}
    top = {v: next(e for e in s.evaluations if e.fp == 400.0) for v, s in found.items()}
    assert top["feedthrough"] == top["nostate"]
    assert top["nostate"].status == "diverged" and top["nostate"].t_fail == QUICK2.t_perturb
    assert np.isfinite(top["nostate"].max_error)
    assert found["feedthrough"].evaluations == found["nostate"].evaluations
