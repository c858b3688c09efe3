"""Sweep statistics against independent truth, noise and saturation, run rows and progress lines."""

import io
import json
import math

import numpy as np
import pytest
from scipy import optimize, stats

from scara_cosim.control.registry import make_controller
from scara_cosim.engine.progress import RunProgress
from scara_cosim.engine.worker import WorkerContext
from scara_cosim.fmi.co_simulation import Plant
from scara_cosim.fmi.instance import PlantError
from scara_cosim.model.parameters import nominal_parameters
from scara_cosim.model.trajectory import FlowerTrajectory
from scara_cosim.sim.master import simulate
from scara_cosim.sweep.execute import SweepSetup, run_point
from scara_cosim.sweep.measurement import MeasuredController
from scara_cosim.sweep.plan import plan_runs
from scara_cosim.sweep.spec import parse_spec
from scara_cosim.sweep.summary import ecdf, rank_correlation, wilson_interval


def _score_bounds(k, n, z):
    """Wilson's bounds as the roots of the score statistic (independent of the closed form)."""
    p_hat = k / n

    def g(p):
        return (p_hat - p) ** 2 - z * z * p * (1 - p) / n

    tiny = 1e-12  # g vanishes at p_hat itself when k is 0 or n: bracket beside it
    lo = 0.0 if k == 0 else optimize.brentq(g, tiny, p_hat - tiny)
    hi = 1.0 if k == n else optimize.brentq(g, p_hat + tiny, 1.0 - tiny)
    return lo, hi


@pytest.mark.parametrize("k, n", [(0, 10), (1, 10), (5, 10), (10, 10), (37, 200), (199, 200)])
def test_wilson_interval_is_the_score_test_inversion(k, n):
    z = stats.norm.ppf(0.975)
    np.testing.assert_allclose(wilson_interval(k, n), _score_bounds(k, n, z), atol=1e-12)


def test_wilson_known_value_and_bad_input():
    # k = 0: the upper bound is z^2 / (n + z^2)
    z2 = stats.norm.ppf(0.975) ** 2
    np.testing.assert_allclose(wilson_interval(0, 10)[1], z2 / (10 + z2), rtol=1e-14)
    for args in ((3, 2), (-1, 5), (0, 0)):
        with pytest.raises(ValueError):
            wilson_interval(*args)


@pytest.mark.parametrize("n", [3, 6, 10, 27, 35])
def test_wilson_interval_reaches_0_and_1_exactly_at_the_ends(n):
    """At k = 0 and k = n the bounds are 0 and 1 exactly (the interval contains p_hat);
    rounding once put them 1e-17 inside, which broke the error bars of the figure."""
    assert wilson_interval(0, n)[0] == 0.0
    assert wilson_interval(n, n)[1] == 1.0
    assert wilson_interval(0, n)[0] <= 0.0 <= wilson_interval(0, n)[1]


def test_success_figure_draws_certain_success_and_failure(tmp_path):
    from scara_cosim.report.sweep_figures import plot_success

    rows = [{"label": key, "runs": n, "p_success": k / n, "wilson95": list(wilson_interval(k, n))}
            for key, k, n in (("all", 6, 6), ("none", 0, 6), ("some", 2, 7))]
    path = plot_success({"name": "ends", "controllers": rows}, tmp_path / "s.png")
    assert path.stat().st_size > 0


def test_ecdf_counts_missing_runs_as_infinite():
    x, p = ecdf([3.0, 1.0, None, 2.0, math.nan], total=5)
    np.testing.assert_array_equal(x, [1.0, 2.0, 3.0])
    np.testing.assert_allclose(p, [0.2, 0.4, 0.6])
    with pytest.raises(ValueError):
        ecdf([1.0, 2.0], total=1)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rank_correlation_matches_scipy(seed):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=50)
    y = np.round(x + rng.normal(size=50), 1)  # ties
    ok = (y > 0).astype(float)                # a 0/1 outcome, as success is
    for other in (y, ok):
        np.testing.assert_allclose(rank_correlation(x, other),
                                   stats.spearmanr(x, other).statistic, rtol=1e-12)
    assert rank_correlation(x, np.ones(50)) is None


def test_noise_and_saturation_reach_the_law_and_the_plant():
    law = make_controller("pd")
    noise = [[1e-3 * (k + 1), -2e-3, 3e-3, -4e-3] for k in range(11)]
    wrapped = MeasuredController(law, 0.01, noise, limits=(0.5, 100.0))
    ref = FlowerTrajectory().joint_references(np.arange(11) * 0.01,
                                              nominal_parameters()).rows_as_lists()
    y = [0.1, 0.2, 0.3, 0.4]
    for k in (0, 3, 10):
        measured = [y[i] + noise[k][i] for i in range(4)]
        tau1, tau2 = law.torque(k * 0.01, (), measured, ref[k])
        assert wrapped.torque(k * 0.01, (), y, ref[k]) == (max(-0.5, min(0.5, tau1)), tau2)
    assert abs(law.torque(0.0, (), y, ref[0])[0]) > 0.5  # the limit did act


def test_saturated_run_never_exceeds_the_limits():
    limits = (6.0, 3.0)
    res = simulate(MeasuredController(make_controller("pd"), 1e-3, None, limits), 1.0)
    assert np.abs(res.log.torque).max(axis=0).tolist() == list(limits)  # PD saturates early


SPEC = """
name = "rows"
controllers = ["pd"]
samples = 3
seed = 5
t_end = 1.0
[uncertain.fc1]
distribution = "uniform"
low = 0.5
high = 1.5
[uncertain.M22_0]
distribution = "normal"
mean = 1.0
std = 3.0
[success]
max_error = 0.5
after = 0.5
"""


def test_rows_on_a_reused_plant_equal_fresh_runs(fmu_path):
    spec = parse_spec(SPEC)
    setup = SweepSetup.from_spec(spec)
    context = WorkerContext(fmu_path)
    try:
        rows = [run_point(setup, p, context) for p in plan_runs(spec)]
    finally:
        context.close()
    assert [r["status"] for r in rows] == ["ok", "ok", "rejected"]  # this seed's draws
    for point, row in zip(plan_runs(spec), rows):
        plant = Plant(fmu_path)
        try:
            fresh = simulate(make_controller("pd"), 1.0, overrides=dict(point.plant),
                             plant=plant)
        except PlantError as exc:  # M22_0 < 0: M(q) is not positive definite at t = 0
            assert row["status"] == "rejected" and row["reason"] == str(exc)
            continue
        finally:
            plant.close()
        assert row["status"] in (fresh.status, "off-track")
        if fresh.metrics is not None:
            assert (row["ise_x"], row["itse_y"]) == (fresh.metrics.ise_x, fresh.metrics.itse_y)
        if fresh.status != "ok":
            assert row["t_fail"] == fresh.t_fail and row["reason"] == fresh.reason


def test_rejected_value_is_a_row(fmu_path):
    spec = parse_spec(SPEC.replace("M22_0", "h_internal"))
    setup = SweepSetup.from_spec(spec)
    context = WorkerContext(fmu_path)
    try:
        rows = [run_point(setup, p, context) for p in plan_runs(spec)]
    finally:
        context.close()
    bad = [r for r in rows if r["h_internal"] <= 0.0]
    assert bad, "the seed should draw a non-positive h_internal"
    assert all(r["status"] == "rejected" and "h_internal" in r["reason"] for r in bad)


def test_progress_plain_lines_when_not_a_terminal_say_the_statuses_of_the_rows():
    out = io.StringIO()
    bar = RunProgress("sweep x", 4, stream=out, interval=0.0)
    for status in ("ok", "off-track", "off-track", "diverged"):
        bar.update(1, {status: 1} if status != "ok" else None)
    text = out.getvalue()
    assert "\r" not in text and text.count("\n") == 4
    # the words of the result files (docs/result-files.md's status), not "3 failed"
    assert "sweep x: 4/4 runs (100 %), 1 ok, 1 diverged, 2 off-track" in text.splitlines()[-1]
    assert "failed" not in text and "runs/s" in text and "ETA" in text


def test_progress_terminal_draws_one_bar_and_quiet_is_silent():
    out = io.StringIO()
    bar = RunProgress("s", 2, stream=out, tty=True, refresh=0.0, failures=False)
    bar.update(1)
    bar.update(1)
    drawn = out.getvalue()
    assert "\x1b[" in drawn and "2/2 runs, elapsed 0 s, ETA 0 s" in drawn
    quiet = io.StringIO()
    bar = RunProgress("s", 2, stream=quiet, quiet=True)
    bar.update(2)
    bar.close()
    assert quiet.getvalue() == ""


RERUN = """
name = "rerun"
controllers = ["pd", "id"]
samples = 2
seed = 9
t_end = 1.5
[uncertain.fc1]
distribution = "uniform"
low = 0.7
high = 1.3
[uncertain.M22_0]
distribution = "normal"
mean = 1.0
std = 0.1
[grid]
dt = [0.001, 0.0015]
[grid.gains.pd]
kp = [30.0, [50.0, 25.0]]
"""


def test_a_row_reruns_alone_with_scara_cosim_run(fmu_path, tmp_path, capsys):
    from scara_cosim.app.cli import main

    spec = parse_spec(RERUN)
    setup, context = SweepSetup.from_spec(spec), WorkerContext(fmu_path)
    try:
        points = plan_runs(spec)
        rows = [run_point(setup, p, context) for p in points]
    finally:
        context.close()
    for point, row in list(zip(points, rows))[::3]:
        argv = ["run", "--controller", point.controller, "--t-end", "1.5", "--dt",
                repr(point.dt), "--quiet", "--json", str(tmp_path / "row.json")]
        for name, value in point.plant:
            argv += ["--plant", f"{name}={value!r}"]
        for name, value in point.gains:
            argv += ["--gain", f"{name}=" + (",".join(map(repr, value))
                                             if isinstance(value, tuple) else repr(value))]
        assert main(argv) == 0
        data = json.loads((tmp_path / "row.json").read_text())
        assert (data["ise"]["x"], data["ise"]["y"]) == (row["ise_x"], row["ise_y"])
        assert (data["itse"]["x"], data["itse"]["y"]) == (row["itse_x"], row["itse_y"])


@pytest.mark.parametrize("value, fragments", [
    ("fc3=1.0", ["--plant fc3=1.0", "unknown FMU parameter 'fc3'", "accepted:", "fc1"]),
    ("q1=0.5", ["unknown FMU parameter 'q1'"]),
    ("fc1=-1", ["--plant fc1=-1.0", "below its minimum 0"]),
    ("l1=0", ["--plant l1=0.0", "must stay above 0"]),
    ("fc1=nan", ["fc1=nan is not finite"]),
    ("fc1", ["--plant 'fc1' must look like NAME=NUMBER"]),
    ("fc1=abc", ["--plant 'fc1=abc' must look like NAME=NUMBER"]),
])
def test_bad_plant_values_are_refused(value, fragments, capsys):
    from scara_cosim.app.cli import main

    with pytest.raises(SystemExit) as info:
        main(["run", "--controller", "pd", "--t-end", "0.01", "--plant", value])
    assert info.value.code == 2
    err = capsys.readouterr().err
    for fragment in fragments:
        assert fragment in err, err


def test_the_store_keeps_writing_where_it_was_opened(fmu_path, tmp_path, monkeypatch):
    # fmpy moves the working directory while another thread loads an FMU: a store
    # opened on a relative folder must not follow it
    from pathlib import Path

    import pandas as pd

    from scara_cosim.sweep.store import RunStore

    spec = parse_spec(SPEC)
    context = WorkerContext(fmu_path)
    try:
        rows = [run_point(SweepSetup.from_spec(spec), p, context) for p in plan_runs(spec)]
    finally:
        context.close()
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    monkeypatch.chdir(tmp_path / "a")
    store = RunStore(Path("sweep"), spec)
    monkeypatch.chdir(tmp_path / "b")
    store.write(rows)
    assert store.run_ids() == {r["run_id"] for r in rows}
    assert len(pd.read_parquet(tmp_path / "a" / "sweep" / "runs")) == len(rows)
    assert not (tmp_path / "b" / "sweep").exists()
