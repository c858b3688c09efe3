"""A task whose key the Dask scheduler forgets is sent again, not reported as failed; one the engine itself stops is not sent again."""

import threading
import time

import pytest
from distributed import Client, Future

from scara_cosim.engine import Engine
from scara_cosim.engine.errors import TaskFailed

from support.worker_endings import sleep_a_little


def _forget_one_key(address: str, done: list) -> None:
    """From a client of its own, make the scheduler forget a running batch task's key, as
    it does for a result lost with every worker that held it."""
    with Client(address, timeout="10s") as other:
        for _ in range(100):
            keys = [k for k in other.run_on_scheduler(lambda dask_scheduler: list(
                dask_scheduler.tasks)) if str(k).startswith("scara-cosim-")]
            if keys:
                other.cancel([Future(keys[0], other)], force=True)
                done.append(keys[0])
                return
            time.sleep(0.05)


@pytest.fixture(scope="module")
def engine():
    with Engine(2) as running:
        yield running


def test_a_task_the_scheduler_forgot_is_sent_again(engine):
    done: list = []
    side = threading.Thread(target=_forget_one_key,
                            args=(engine.client.scheduler.address, done))
    side.start()
    got = dict(engine.stream(sleep_a_little, [(1, 2), (3,), (4, 5)]))
    side.join()
    assert done, "no batch task was seen on the scheduler"
    assert got == {0: [1, 2], 1: [3], 2: [4, 5]}


def test_a_task_the_engine_stopped_is_not_sent_again(engine):
    threading.Timer(0.3, engine.stop).start()
    with pytest.raises(TaskFailed, match="was cancelled"):
        dict(engine.stream(sleep_a_little, [(1,), (2,)]))
