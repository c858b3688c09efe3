"""The engine on real Dask clusters: sweeps on 1 and 2 local workers, the study's runs and searches, an external cluster losing a worker, SIGKILL and resume."""

import dataclasses
import json
import os
import signal
import sys
import time

import numpy as np
import pandas as pd
import pytest

from scara_cosim.app.cli import main
from scara_cosim.engine.cluster import Engine
from scara_cosim.engine.worker import WorkerContext
from scara_cosim.report.sweep import write_sweep_report
from scara_cosim.study.experiments import ExperimentRun, run_tasks
from scara_cosim.study.robustness import search_all
from scara_cosim.sweep.execute import SweepSetup, run_point
from scara_cosim.sweep.plan import columns, plan_runs
from scara_cosim.sweep.runner import run_sweep
from scara_cosim.sweep.spec import parse_spec
from scara_cosim.sweep.store import read_runs
from scara_cosim.sweep.summary import wilson_interval
from support.processes import start_process, stop_process

SPEC = """
name = "engine test"
controllers = ["pd", "id"]
samples = 10
seed = 3
t_end = 3.0
[uncertain.fc1]
distribution = "uniform"
low = 0.8
high = 1.2
[uncertain.M22_0]
distribution = "uniform"
low = 0.8
high = 1.2
[noise]
q = 1e-4
qd = 1e-3
[limits]
tau = [15.0, 8.0]
[grid]
dt = [0.001, 0.002]
[success]
max_error = 0.1265
after = 1.5
"""
N_RUNS = 2 * 2 * 10
CONTRACT = ("run_id", "controller", "sample", "dt", "fc1", "M22_0", "status", "ise_x",
            "ise_y", "itse_x", "itse_y", "max_error", "t_fail", "wall_time", "loop")


def _table(out):
    # which loop ran may differ (auto), never the numbers: tests/test_compiled_loop.py
    return read_runs(out).drop(columns=["wall_time", "loop"])


@pytest.fixture(scope="module")
def spec():
    return parse_spec(SPEC)


@pytest.fixture(scope="module")
def serial(spec, fmu_path):
    """The rows computed in a plain loop in this process: the table every cluster must give."""
    setup, context = SweepSetup.from_spec(spec), WorkerContext(fmu_path)
    try:
        rows = [run_point(setup, p, context) for p in plan_runs(spec)]
    finally:
        context.close()
    frame = pd.DataFrame(rows, columns=list(columns(spec))).drop(columns=["wall_time", "loop"])
    return frame.astype({c: float for c in frame.columns
                         if c not in ("run_id", "controller", "status", "reason", "sample")})


@pytest.fixture(scope="module")
def engine():
    """One LocalCluster of 2 workers for the module: starting one costs seconds."""
    with Engine(2) as running:
        yield running


@pytest.fixture(scope="module")
def two_workers(spec, engine, tmp_path_factory):
    out = tmp_path_factory.mktemp("two") / "sweep"
    outcome = run_sweep(spec, out, engine=engine, quiet=True)
    write_sweep_report(out, outcome.summary, spec.canonical())
    return out, outcome


def test_local_cluster_of_two_workers(two_workers, serial):
    out, outcome = two_workers
    assert (outcome.runs, outcome.ran, outcome.skipped) == (N_RUNS, N_RUNS, 0)
    raw = pd.read_parquet(out / "runs")
    assert set(CONTRACT) <= set(raw.columns) and len(raw) == N_RUNS
    assert raw["run_id"].is_unique
    pd.testing.assert_frame_equal(_table(out), serial, check_exact=True)
    assert set(serial["status"]) >= {"ok", "off-track"}  # the criterion separates runs


def test_summary_and_report_follow_the_table(two_workers, spec):
    out, _ = two_workers
    manifest = json.loads((out / "sweep.json").read_text())
    assert manifest["status"] == "complete" and manifest["spec_hash"] == spec.hash()
    summary = json.loads((out / "summary.json").read_text())
    table = read_runs(out)
    for entry in summary["controllers"]:
        rows = table[table["controller"] == entry["key"]]
        k = int((rows["status"] == "ok").sum())
        assert (entry["runs"], entry["successes"]) == (len(rows), k)
        assert entry["wilson95"] == list(wilson_interval(k, len(rows)))
        assert set(entry["sensitivity"]) == {"dt", "fc1", "M22_0"}
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") == 2 and 'src="http' not in page


def test_one_worker_gives_the_same_rows(spec, serial, tmp_path):
    run_sweep(spec, tmp_path / "one", workers=1, quiet=True, chunk=7, outputs=False)
    pd.testing.assert_frame_equal(_table(tmp_path / "one"), serial, check_exact=True)


def test_folder_of_a_sweep_is_protected(two_workers, tmp_path, capsys):
    out, _ = two_workers
    spec_file = tmp_path / "spec.toml"
    spec_file.write_text(SPEC)
    with pytest.raises(SystemExit) as info:
        main(["sweep", "run", str(spec_file), "--out", str(out)])
    assert info.value.code == 2 and "--resume" in capsys.readouterr().err
    spec_file.write_text(SPEC.replace("samples = 10", "samples = 11"))
    with pytest.raises(SystemExit) as info:
        main(["sweep", "run", str(spec_file), "--out", str(out), "--resume"])
    err = capsys.readouterr().err
    assert info.value.code == 2 and "the spec changed" in err and "samples" in err


def test_resume_of_a_complete_sweep_runs_nothing(two_workers, spec, serial, engine):
    out, _ = two_workers
    outcome = run_sweep(spec, out, resume=True, quiet=True, outputs=False, engine=engine)
    assert (outcome.ran, outcome.skipped) == (0, N_RUNS)
    pd.testing.assert_frame_equal(_table(out), serial, check_exact=True)


# -- the study's batches on the same engine ------------------------------------------------

def _same_run(a, b):
    assert (a.status, a.t_fail, a.reason) == (b.status, b.t_fail, b.reason)
    np.testing.assert_array_equal(a.log.outputs, b.log.outputs)
    np.testing.assert_array_equal(a.log.torque, b.log.torque)
    assert a.metrics == b.metrics


def test_study_runs_on_the_cluster_are_the_in_process_runs(engine):
    """Experiments and probes on Dask workers (their FMU copy, a reused plant) give the
    numbers of a fresh plant in this process, bit for bit, in the order of the tasks."""
    tasks = [ExperimentRun("id", 2.0, fp=30.0, t_perturb=1.0),
             ExperimentRun("pd", 2.0, overrides=(("fc1", 0.0),)),
             ExperimentRun("smcd", 1.5, dt=0.002), ExperimentRun("pd", 1.0, fp=300.0, t_perturb=0.5)]
    here = run_tasks(tasks, workers=1)
    there = run_tasks(tasks, engine=engine)
    assert [r.controller for r in there] == ["id", "pd", "smcd", "pd"]
    assert there[3].status == "diverged"
    for a, b in zip(here, there):
        _same_run(a, b)


def _malloc_trim_threshold(_item):
    import os

    return os.environ.get("MALLOC_TRIM_THRESHOLD_")


def test_the_workers_keep_glibcs_adaptive_mmap_threshold(engine):
    """Dask would start them with MALLOC_TRIM_THRESHOLD_, which maps every run's signal log
    afresh (benchmarks/bench_worker_memory.py); the embedded cluster unsets it."""
    assert engine.map(_malloc_trim_threshold, [0, 1]) == [None, None]


def test_fp_searches_on_the_cluster_are_the_in_process_searches(engine):
    kwargs = {"t_perturb": 2.0, "t_end": 3.0, "tol": 10.0, "coarse": 3}
    done = []
    here = search_all(["pd", "id"], workers=1, **kwargs)
    there = search_all(["pd", "id"], engine=engine, progress=lambda d, n: done.append((d, n)),
                       **kwargs)
    assert list(there) == ["pd", "id"] and done == [(1, 2), (2, 2)]
    assert here["pd"].fp_failed is not None  # a bisection ran, not only the scan
    for key in here:
        np.testing.assert_equal([dataclasses.astuple(e) for e in there[key].evaluations],
                                [dataclasses.astuple(e) for e in here[key].evaluations])
        assert there[key].fp_tolerated == here[key].fp_tolerated


def test_external_cluster_loses_a_worker(dask_cluster, spec, serial, tmp_path):
    client = dask_cluster
    before = client.run(os.getpid)
    killed = {}

    def kill_a_busy_worker(rows):
        if killed:
            return
        busy = {w: keys for w, keys in client.processing().items() if keys}
        assert busy, "no worker had a task in flight"
        worker = max(busy, key=lambda w: len(busy[w]))
        killed["pid"], killed["tasks"] = before[worker], len(busy[worker])
        os.kill(killed["pid"], signal.SIGKILL)

    outcome = run_sweep(spec, tmp_path / "ext", scheduler=client.scheduler.address, chunk=1,
                        quiet=True, on_chunk=kill_a_busy_worker, outputs=False)
    assert killed["tasks"] >= 1 and outcome.ran == N_RUNS
    pd.testing.assert_frame_equal(_table(tmp_path / "ext"), serial, check_exact=True)
    client.wait_for_workers(2, timeout=60)  # the nanny started a replacement
    after = set(client.run(os.getpid).values())
    assert killed["pid"] not in after and len(after) == 2


def test_sigkill_then_resume_gives_the_uninterrupted_table(spec, serial, engine, tmp_path):
    spec_file, out = tmp_path / "spec.toml", tmp_path / "killed"
    spec_file.write_text(SPEC)
    proc = start_process([sys.executable, "-m", "scara_cosim.app.cli", "sweep", "run", str(spec_file),
                   "--out", str(out), "--workers", "1", "--chunk-size", "1", "--quiet"])
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if (out / "runs").is_dir() and any((out / "runs").glob("part-*.parquet")):
                os.kill(proc.pid, signal.SIGKILL)
                break
            time.sleep(0.002)
        proc.wait(30)
        assert proc.returncode == -signal.SIGKILL
    finally:
        stop_process(proc)
    stored = len(pd.read_parquet(out / "runs"))
    assert 0 < stored < N_RUNS
    outcome = run_sweep(spec, out, resume=True, quiet=True, outputs=False, engine=engine)
    assert (outcome.skipped, outcome.ran) == (stored, N_RUNS - stored)
    pd.testing.assert_frame_equal(_table(out), serial, check_exact=True)
