"""Bounded work per call, in both FMUs: huge, tiny and invalid steps are refused at once, clearly.

Every case runs the FMU in a child process with a time limit, so a call that would not
return fails its test instead of hanging the suite.
"""

import math
import re

import pytest

from support import fmu_child

OK, DISCARD, ERROR = 0, 2, 3
MAX_SUBSTEPS = 100_000         # the documented limit of one doStep (docs/fmu.md)
H_INTERNAL_MIN = 1e-8          # the documented minimum of h_internal
QUICK = 0.1                    # s: a refusal takes microseconds; this allows a loaded machine
START = {"q1": 0.3, "q2": -0.5}


def _only_error_line(result, *fragments):
    assert len(result.log) == 1, result.log
    for fragment in fragments:
        assert fragment in result.log[0], result.log[0]


def _substeps_named(line):
    """The substep count a refusal names (float, inf allowed)."""
    match = re.search(r"needs (\S+) substeps", line)
    assert match, line
    return float(match.group(1))


@pytest.mark.parametrize("h", [1e5, 1e9, 1e308])
def test_a_step_over_the_work_limit_is_refused_at_once(any_fmu_path, any_fmu_files, h):
    step, last, q = fmu_child.run_calls(
        any_fmu_path, [("step", 0.0, h), ("last_time",), ("get", ["q1", "q2"])], start_values=START)
    assert step.status == DISCARD and step.seconds < QUICK, step
    _only_error_line(step, f"{any_fmu_files.fn('fmi2DoStep')}: the step from t = 0 to",
                     f"at most {MAX_SUBSTEPS}",
                     "h_internal = 0.0001")
    assert _substeps_named(step.log[0]) == pytest.approx(h / 1e-4, rel=1e-9)  # inf for 1e308
    # refused before any work: nothing advanced, and the status says so
    assert last.value == 0.0
    assert q.value == [START["q1"], START["q2"]]


@pytest.mark.parametrize("h", [math.inf, -math.inf, math.nan, 0.0, -1e-3])
def test_invalid_step_sizes_are_errors(any_fmu_path, any_fmu_files, h):
    (step,) = fmu_child.run_calls(any_fmu_path, [("step", 0.0, h)], start_values=START)
    assert step.status == ERROR and step.seconds < QUICK, step
    _only_error_line(step, f"{any_fmu_files.fn('fmi2DoStep')}: communicationStepSize",
                     "must be finite and > 0")


def _initialise_then(*calls):
    return [("setupExperiment",), ("enterInitializationMode",), ("exitInitializationMode",),
            *calls]


@pytest.mark.parametrize("h_internal", [1e-12, 1e-300, 9e-9])
def test_h_internal_below_its_minimum_is_refused(any_fmu_path, h_internal):
    results = fmu_child.run_calls(
        any_fmu_path, [("set", {"h_internal": h_internal}),
                   *_initialise_then(("step", 0.0, 1e-3), ("last_time",))],
        initialize=False)
    refused, step, last = results[0], results[-2], results[-1]
    assert refused.status == DISCARD, refused
    _only_error_line(refused, f"h_internal = {h_internal!r} is out of range",
                     f"must be >= {H_INTERNAL_MIN:g}")
    # the default h_internal stayed, so the step runs normally and advances
    assert step.status == OK and step.seconds < QUICK, step
    assert last.value == 1e-3


def test_the_smallest_h_internal_still_bounds_the_work(any_fmu_path):
    results = fmu_child.run_calls(
        any_fmu_path, [("set", {"h_internal": H_INTERNAL_MIN}),
                   *_initialise_then(("step", 0.0, 1e-3), ("last_time",), ("step", 1e-3, 1.0),
                                     ("last_time",))],
        initialize=False)
    small, first, big, last = results[0], results[-4], results[-2], results[-1]
    assert small.status == OK
    assert first.status == OK  # 1e5 substeps: within the limit
    assert big.status == DISCARD and big.seconds < QUICK, big
    _only_error_line(big, f"at most {MAX_SUBSTEPS}")
    assert _substeps_named(big.log[0]) == pytest.approx(1.0 / H_INTERNAL_MIN, rel=1e-9)
    assert last.value == 1e-3


def test_a_step_below_the_time_resolution_is_refused(any_fmu_path, any_fmu_files):
    """At t = 1e6 s a step of 1e-12 s cannot move the clock: refused, not OK-in-place."""
    results = fmu_child.run_calls(
        any_fmu_path, [("setupExperiment", None, 1e6), ("enterInitializationMode",),
                   ("exitInitializationMode",), ("step", 1e6, 1e-12), ("last_time",)],
        initialize=False)
    step, last = results[-2], results[-1]
    assert step.status == DISCARD and step.seconds < QUICK, step
    _only_error_line(step, any_fmu_files.fn("fmi2DoStep"), "does not advance the time")
    assert last.value == 1e6


@pytest.mark.parametrize("h", [1e-3, 0.37, 10.0])
def test_accepted_steps_advance_the_time(any_fmu_path, h):
    """Whatever the step within the limit, an OK step has advanced to t + h."""
    step, last = fmu_child.run_calls(any_fmu_path, [("step", 0.0, h), ("last_time",)],
                                     start_values=START)
    assert step.status == OK, step
    assert last.value == h
