"""A run that ends its worker costs that run alone, and workers that never come back end the client with one line: sweeps as subprocesses on local clusters of 2, the engine's retry rule."""

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import dask
import pytest

from scara_cosim.engine import Engine, WorkerContext
from scara_cosim.sweep import SweepSetup, parse_spec, plan_runs, read_runs
from scara_cosim.sweep.execute import run_point
from support.processes import local_dask_cluster
from support.worker_endings import each_times_ten_dies_on_zero, sleep_a_little

ROOT = Path(__file__).resolve().parents[1]
SPEC = """
name = "crash beside pd"
controllers = [{controllers}]
samples = 2
seed = 5
t_end = {t_end}
[uncertain.fc1]
distribution = "uniform"
low = 0.8
high = 1.2
"""
#: A bound no sweep here comes near (they take 5 to 20 s on a shared 2-core machine).
BOUND = 150


def _sweep(tmp_path, controllers: str, *flags: str, t_end: float = 1.0, **env: str):
    """``sweep run`` of SPEC as a subprocess: (exit code, stderr lines, seconds, out)."""
    spec, out = tmp_path / "spec.toml", tmp_path / "out"
    spec.write_text(SPEC.format(controllers=controllers, t_end=t_end))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "tests")]),
           **env}
    start = time.monotonic()
    done = subprocess.run([sys.executable, "-m", "scara_cosim.app.cli", "sweep", "run",
                           str(spec), "--out", str(out), "--workers", "2", "--quiet",
                           "--stepper", "python", *flags],
                          capture_output=True, text=True, timeout=BOUND, env=env, cwd=ROOT)
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    return done.returncode, lines, time.monotonic() - start, out


def _rows_in_this_process(controllers: str, fmu_path) -> list[dict]:
    """The rows of SPEC run one after the other here: the truth every sweep must give."""
    spec = parse_spec(SPEC.format(controllers=controllers, t_end=1.0))
    setup, context = SweepSetup.from_spec(spec, "python"), WorkerContext(fmu_path)
    try:
        return [run_point(setup, p, context) for p in plan_runs(spec)]
    finally:
        context.close()


def _same(a, b) -> bool:
    """Equal values; a null float is stored as NaN, and NaN equals NaN here."""
    a, b = (float("nan") if v is None else v for v in (a, b))
    return a == b or (isinstance(a, float) and isinstance(b, float) and a != a and b != b)


def _equal(stored: dict, truth: dict) -> bool:
    """Every stored value equal but run_id, which hashes the spec, and the wall time."""
    return all(_same(stored[k], truth[k]) for k in set(truth) - {"run_id", "wall_time"})


def test_a_controller_fmu_that_aborts_loses_exactly_its_own_rows(controller_fmus, fmu_path,
                                                                  tmp_path):
    """The issue's reproducer, in one chunk: PD's runs beside the aborting FMU's. Today the
    whole chunk is lost. Allowed failures at 1 keeps it short. A lost-worker timeout of
    0 s makes a LocalCluster close the nanny of each worker that dies, for good: an engine
    that did not override it would be left without workers."""
    crash = str(controller_fmus("crash"))
    code, err, seconds, out = _sweep(
        tmp_path, f'"pd", "{crash}"', "--chunk-size", "4",
        DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES="1",
        DASK_DISTRIBUTED__DEPLOY__LOST_WORKER_TIMEOUT="0s")
    assert code == 0 and len(err) == 1 and err[0].startswith("4 runs now"), err
    table = read_runs(out).to_dict("records")
    crashed = [r for r in table if r["controller"] == crash]
    assert [r["status"] for r in crashed] == ["error", "error"]
    assert {r["reason"] for r in crashed} == {
        "the worker process running it died 2 times (the controller or the plant ended the "
        "process; nothing of the run was kept)"}
    stored = [r for r in table if r["controller"] == "pd"]
    truth = _rows_in_this_process('"pd"', fmu_path)
    assert len(stored) == len(truth) == 2
    assert all(_equal(a, b) for a, b in zip(stored, truth)), (stored, truth)
    assert {r["status"] for r in stored} <= {"ok", "off-track"}


def test_a_sweep_whose_workers_never_come_back_ends_with_one_line(controller_fmus, tmp_path):
    """A cluster of workers without nannies: each run of the aborting FMU ends a worker for
    good, and none is left. Today the client waits for ever; it must end within the
    no-workers timeout (3 s here) with one line, exit 1, and keep the rows it stored."""
    crash = str(controller_fmus("crash"))
    with local_dask_cluster(tmp_path, nanny=False) as client:
        code, err, seconds, out = _sweep(
            tmp_path, f'"pd", "{crash}"', "--chunk-size", "1", "--scheduler",
            client.scheduler.address, DASK_DISTRIBUTED__SCHEDULER__NO_WORKERS_TIMEOUT="3s")
    assert code == 1 and len(err) == 1, err
    assert err[0].startswith("scara-cosim: no Dask worker left for 3 s; ")
    assert err[0].endswith("(the finished runs are kept: rerun with --resume)")
    table = read_runs(out)
    assert set(table["controller"]) <= {"pd"} and len(table) <= 2
    assert set(table["status"]) <= {"ok", "off-track"}


@pytest.fixture(scope="module")
def engine():
    """2 workers; a task fails as KilledWorker after 2 deaths (Dask's default: 4)."""
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}), Engine(2) as running:
        yield running


def test_a_chunk_whose_worker_died_is_retried_item_by_item(engine):
    """Chunk 0 holds the item that ends its worker: its other items are computed, the
    item alone is lost; chunk 1 is untouched."""
    got = dict(engine.stream(each_times_ten_dies_on_zero, [(1, 0, 2), (3, 4)],
                             lost=lambda index, reason: [("lost", index, reason)] * 3))
    assert got[1] == [30, 40]
    assert got[0][0] == 10 and got[0][2] == 20 and got[0][1][:2] == ("lost", 0)
    assert got[0][1][2].startswith("the worker process running it died 2 times")


def test_a_worker_holds_only_the_task_it_runs(engine):
    """So a worker's death counts against the task it ran, never against one waiting
    behind it (Dask places a batch this small at once: 2 tasks on each worker of one
    thread, and 4 deaths behind tasks that end their process fail a task that never ran)."""
    results = []
    batch = threading.Thread(target=lambda: results.extend(
        engine.stream(sleep_a_little, [(i,) for i in range(4)])))
    batch.start()
    held = []
    while batch.is_alive():
        held.append(max(map(len, engine.client.processing().values()), default=0))
        time.sleep(0.05)
    batch.join()
    assert sorted(results) == [(i, [i]) for i in range(4)]
    assert max(held) == 1, held
