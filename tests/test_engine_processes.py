"""The embedded cluster's workers: forked from a server that imported their modules, with this process's environment of the moment."""

import json
import os
import subprocess
import sys
import textwrap
import time

import pytest

from scara_cosim.engine.processes import WORKER_MODULES, forkserver_available

pytestmark = pytest.mark.skipif(not forkserver_available(),
                                reason="no forkserver start method here (Windows): spawn")

# A fresh interpreter: the forkserver starts once per process, with the list of the first
# engine, so in the suite's own process an earlier test's engine would have started it.
_TWO_ENGINES = textwrap.dedent("""
    import json, os, sys
    from scara_cosim.engine import Engine

    def view(names):
        import os, sys
        return ({n: n in sys.modules for n in names}, os.getppid(),
                os.environ.get("SCARA_COSIM_TEST_MARK"), list(sys.path))

    names, root = json.loads(sys.argv[1]), sys.argv[2]
    seen = []
    for mark in ("first", "second"):  # the second engine forks from the first one's server
        os.environ["SCARA_COSIM_TEST_MARK"] = mark
        sys.path.insert(0, os.path.join(root, mark))
        with Engine(2, preload=["json.tool"]) as engine:
            # client.run runs on every worker at once, before any task of ours
            seen.append(list(engine.client.run(view, names).values()))
    print(json.dumps({"pid": os.getpid(), "seen": seen}))
""")


def test_workers_start_with_their_modules_and_todays_environment(tmp_path):
    names = [*WORKER_MODULES, "json.tool"]
    proc = subprocess.run([sys.executable, "-c", _TWO_ENGINES, json.dumps(names), str(tmp_path)],
                          capture_output=True, text=True, timeout=120, env=os.environ)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.splitlines()[-1])
    seen = out["seen"]
    for mark, views in zip(("first", "second"), seen):
        assert len(views) == 2
        for imported, parent, env_mark, path in views:
            assert env_mark == mark  # the environment of when this engine started
            assert str(tmp_path / mark) in path
            assert parent != out["pid"]  # forked from the server, not started from there
            # the second engine's server is the first's: json.tool was on its list then
            assert imported == {n: True for n in names}, imported
    # one server for both engines: its modules imported once in that process's life
    assert len({parent for views in seen for _, parent, _, _ in views}) == 1


def test_a_cluster_closed_while_a_dead_worker_restarts_ends_quietly(monkeypatch):
    """distributed asserts when the cluster closes while a nanny starts a worker again
    (its process has no pid yet): the engine's exit says nothing, and closing once more
    ends every worker process."""
    from distributed.process import AsyncProcess

    from scara_cosim.engine import Engine

    real, calls = AsyncProcess.join, []

    async def join_not_started_once(self, timeout=None):
        calls.append(self)
        if len(calls) == 1:
            raise AssertionError("can only join a started process")
        return await real(self, timeout)

    engine = Engine(2)
    with engine:
        pids = list(engine.client.run(os.getpid).values())
        monkeypatch.setattr(AsyncProcess, "join", join_not_started_once)
    assert calls and engine.client is None
    for pid in pids:  # each worker process ended (the one whose join failed too)
        for _ in range(100):
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                break
            time.sleep(0.05)
        else:
            raise AssertionError(f"worker process {pid} is still running")
