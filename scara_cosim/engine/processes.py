"""How the embedded cluster's worker processes start: forked from one server that imported their modules once.

Dask's default start method, spawn, begins every worker (and every worker restarted after
a crash) as a fresh interpreter that imports distributed, numpy, fmpy, numba and the
project again: about 1.5 s of CPU a worker before its first task, more than a quick
experiment's runs. Where the operating system has it (Linux, macOS), the forkserver
method imports those modules once, in a server process started with the first worker,
and forks each worker from it. The tasks run the same code on the same inputs, so every
result is the same; only the start is cheaper.

Two things a spawned worker had that a forked one must be given:

- the environment of this process when the engine starts (a forked worker would have the
  server's, fixed when the first engine of this process started it): passed as the
  nannies' ``env``, which the worker applies before it imports anything of a task;
- ``sys.path``, which multiprocessing sends to forked and spawned children alike.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Sequence

__all__ = ["WORKER_MODULES", "forkserver_available", "start_config", "inherited_environment"]

#: What every worker of the study imports before its first task: the FMU's plant and
#: worker context (numpy, fmpy), the master and its compiled loop (numba).
WORKER_MODULES = ("scara_cosim.engine.worker", "scara_cosim.sim.master",
                  "scara_cosim.sim.compiled")
#: Dask's key of the worker processes' start method.
_METHOD_KEY = "distributed.worker.multiprocessing-method"


def forkserver_available() -> bool:
    """Whether this platform can fork workers from a server (not on Windows)."""
    return "forkserver" in multiprocessing.get_all_start_methods()


def start_config(preload: Sequence[str] = ()) -> dict:
    """Dask settings that start the workers from a forkserver which has imported
    distributed's own list, :data:`WORKER_MODULES` and ``preload``; empty (spawn, as
    Dask's default) where there is no forkserver.

    The list takes effect when the server starts, with the first worker this process
    starts; an engine started later in the same process forks from that server, and
    imports what it lacks at its first task, as a spawned worker would.
    """
    if not forkserver_available():
        return {}
    import dask
    from distributed.utils import get_mp_context

    with dask.config.set({_METHOD_KEY: "forkserver"}):
        context = get_mp_context()  # sets distributed's list once per process
    from multiprocessing import forkserver

    # the attribute is multiprocessing's own record of the list set on the server
    have = list(getattr(forkserver._forkserver, "_preload_modules", []))
    wanted = [m for m in (*WORKER_MODULES, *preload) if m not in have]
    if wanted:
        context.set_forkserver_preload(have + wanted)
    return {_METHOD_KEY: "forkserver"}


def inherited_environment() -> dict[str, str]:
    """This process's environment as a spawned worker would inherit it, for the nannies'
    ``env``: the variables Dask sets for its workers (``distributed.nanny.pre-spawn-environ``
    and ``.environ``) are left to Dask, which gives them precedence over this environment
    as it does for a spawned worker."""
    import dask

    dask_own = {"PYTHONHASHSEED"}  # a forked worker has the server's hashing, as it must
    for key in ("distributed.nanny.pre-spawn-environ", "distributed.nanny.environ"):
        dask_own.update(dask.config.get(key, {}) or {})
    return {k: v for k, v in os.environ.items() if k not in dask_own}
