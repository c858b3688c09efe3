"""How the engine cuts a sweep into tasks: order kept, chunks even, every worker busy to the end."""

import math

import pytest

from scara_cosim.engine.cluster import CHUNKS_PER_THREAD, TARGET_CHUNK_SECONDS, chunk_size, split


def makespan(n_runs: int, size: int, threads: int) -> int:
    """Runs done by the busiest thread when each free thread takes the next chunk (equal
    run times: what Dask's scheduler does with tasks of one kind)."""
    loads = [0] * threads
    for chunk in split(range(n_runs), size):
        loads[loads.index(min(loads))] += len(chunk)
    return max(loads)


@pytest.mark.parametrize("n, size", [(10, 4), (12, 4), (1, 5), (7, 1), (100, 17), (0, 3)])
def test_split_keeps_order_and_evens_the_chunks(n, size):
    chunks = split(list(range(n)), size)
    assert [i for c in chunks for i in c] == list(range(n))
    assert len(chunks) == math.ceil(n / size)
    lengths = {len(c) for c in chunks}
    assert max(lengths, default=0) <= size
    assert max(lengths, default=0) - min(lengths, default=0) <= 1


def test_split_refuses_a_size_below_one():
    with pytest.raises(ValueError, match="size=0"):
        split([1, 2], 0)


# (runs, seconds per run, threads): the benchmark's 40 and 200 short runs (on the old
# rule 200 gave 11 tasks of 19 runs, so one of 2 workers ran 114 runs: 1.75x at best),
# a long sweep of short runs, full-length runs, and a cluster of 100
@pytest.mark.parametrize("n_runs, run_s, threads", [
    (40, 0.104, 2), (200, 0.104, 2), (1000, 0.104, 2), (777, 0.3, 2), (3000, 1.04, 2),
    (10_000, 1.04, 100), (500, 0.05, 8),
])
def test_chunks_keep_every_thread_busy_to_the_end(n_runs, run_s, threads):
    size = chunk_size(n_runs, run_s, threads)
    assert size == 1 or size * run_s <= TARGET_CHUNK_SECONDS
    assert math.ceil(n_runs / size) >= min(n_runs, CHUNKS_PER_THREAD * threads)
    # the busiest thread does at most 1 % more than an even share
    assert makespan(n_runs, size, threads) <= math.ceil(1.01 * n_runs / threads)


@pytest.mark.parametrize("n_runs, threads", [(1, 1), (1, 4), (5, 2), (13, 2)])
def test_few_runs_get_a_task_each_or_nearly(n_runs, threads):
    size = chunk_size(n_runs, 0.1, threads)
    assert makespan(n_runs, size, threads) <= math.ceil(n_runs / threads) + 1
