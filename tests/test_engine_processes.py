"""The embedded cluster's workers: forked from a server that imported their modules, with this process's environment of the moment."""

import os

import pytest

from scara_cosim.engine import Engine
from scara_cosim.engine.processes import WORKER_MODULES, forkserver_available

pytestmark = pytest.mark.skipif(not forkserver_available(),
                                reason="no forkserver start method here (Windows): spawn")


def _worker_view(names):
    """On a worker: which of ``names`` are imported, its parent's pid, its environment's
    marker and its sys.path."""
    import os
    import sys

    return ({n: n in sys.modules for n in names}, os.getppid(),
            os.environ.get("SCARA_COSIM_TEST_MARK"), list(sys.path))


def test_workers_start_with_their_modules_and_todays_environment(monkeypatch, tmp_path):
    names = [*WORKER_MODULES, "json.tool"]
    seen = []
    for mark in ("first", "second"):  # the second engine forks from the first one's server
        monkeypatch.setenv("SCARA_COSIM_TEST_MARK", mark)
        monkeypatch.syspath_prepend(str(tmp_path / mark))
        with Engine(2, preload=["json.tool"]) as engine:
            # client.run runs on every worker at once, before any task of ours
            seen.append(list(engine.client.run(_worker_view, names).values()))
    for mark, views in zip(("first", "second"), seen):
        assert len(views) == 2
        for imported, parent, env_mark, path in views:
            assert env_mark == mark  # the environment of when this engine started
            assert str(tmp_path / mark) in path
            assert parent != os.getpid()  # forked from the server, not started from here
            # the second engine's server is the first's: json.tool was on its list then
            assert imported == {n: True for n in names}, imported
    # one server for both engines: its modules imported once in this process's life
    assert len({parent for views in seen for _, parent, _, _ in views}) == 1
