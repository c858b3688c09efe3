"""A local cluster's workers keep Dask's slow-scratch-folder warning off the command's stderr, and only that one."""

import warnings

from scara_cosim.engine import Engine

SLOW = "Creating scratch directories is taking a surprisingly long time. (1.52s) ..."


def _shown(message: str) -> int:
    """Warnings of ``message`` the process's filters let through (run on a worker)."""
    with warnings.catch_warnings(record=True) as seen:
        warnings.warn(message, UserWarning, stacklevel=1)
    return len(seen)


def test_a_worker_drops_the_slow_scratch_warning_and_shows_others():
    with Engine(workers=1) as engine:
        client = engine.client
        assert client.submit(_shown, SLOW, pure=False).result() == 0
        assert client.submit(_shown, "another warning", pure=False).result() == 1
