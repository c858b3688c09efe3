"""Ordinary plants never stall the stick/slip decision: a seeded sweep with no refused step."""

import sys
from pathlib import Path

from scara_cosim.sweep.runner import run_sweep
from scara_cosim.sweep.spec import load_spec
from scara_cosim.sweep.store import read_runs

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from bench_friction_sweep import SPEC, fmu_refusals  # noqa: E402


def test_no_step_is_refused_on_plants_within_20_percent(tmp_path, fmu_path):
    spec = load_spec(SPEC, quick=True)
    assert len(spec.controllers) == 6 and spec.noise is None
    # in this process: a refusal does not depend on where a run runs
    run_sweep(spec, tmp_path / "sweep", workers=1, quiet=True, fmu=fmu_path, outputs=False)
    runs = read_runs(tmp_path / "sweep")
    assert len(runs) == spec.n_runs == 180
    assert fmu_refusals(runs).empty, fmu_refusals(runs)[["controller", "reason"]].to_string()


def test_the_refusal_filter_keeps_only_spurious_refusals():
    import pandas as pd

    reasons = ["fmi2DoStep failed: [DISCARD] friction modes keep switching at t = 0.0004",
               "fmi2DoStep failed: [DISCARD] M(q) is not positive definite at t = 3",
               "error norm 0.2 m >= 0.1 m after t = 1 s", ""]
    runs = pd.DataFrame({"reason": reasons, "controller": ["pd"] * 4})
    assert fmu_refusals(runs)["reason"].tolist() == reasons[:1]
