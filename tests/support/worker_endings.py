"""Engine tasks for the tests of lost workers: one that ends its worker process on one item, one that holds its worker a second."""

from __future__ import annotations

import multiprocessing
import os
import time

__all__ = ["each_times_ten_dies_on_zero", "sleep_a_little"]


def _in_a_worker() -> bool:
    return multiprocessing.parent_process() is not None  # never the test's own process


def each_times_ten_dies_on_zero(chunk: tuple) -> list:
    """An engine task of several items: 10 x each item, but 0 ends the worker process."""
    if 0 in chunk and _in_a_worker():
        os._exit(3)
    return [10 * item for item in chunk]


def sleep_a_little(chunk: tuple) -> list:
    """An engine task that holds its worker for a second."""
    time.sleep(1.0)
    return list(chunk)
