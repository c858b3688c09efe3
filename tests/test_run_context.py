"""Tests of the run context made once at the top and of the reproduction's phases, which return what they computed."""

import pytest

from scara_cosim.app.reproduction import phases
from scara_cosim.app.reproduction.context import ReproductionContext
from scara_cosim.study.context import RunContext

__all__ = []


class _Folder:
    """An output folder that keeps, for ``--resume``, what it was given."""

    def __init__(self, kept=None):
        self.saved, self._kept = {}, kept

    def kept(self, name):
        return self._kept

    def done(self, name, files, value):
        self.saved[name] = value


def _context(folder) -> ReproductionContext:
    return ReproductionContext(run=RunContext.create(None, fmu="plant.fmu"), out=None,
                               quick=True, specs=(), drawer=None, folder=folder)


def test_a_run_context_checks_its_stepper_once():
    with pytest.raises(ValueError, match="stepper='fast' is not one of auto, compiled, python"):
        RunContext.create(None, fmu="plant.fmu", stepper="fast")
    ctx = RunContext.create(None, fmu="plant.fmu")
    assert (ctx.fmu, ctx.stepper, ctx.bar("x")) == ("plant.fmu", "auto", None)
    with pytest.raises(AttributeError):  # frozen: what the phases share does not change
        ctx.stepper = "python"


def test_a_phase_returns_its_value_and_resume_keeps_it():
    folder, calls = _Folder(), []

    def run():
        calls.append(1)
        return {"pd": 1.0}, {"table1": "table1.json"}

    assert phases._phase(_context(folder), "experiment 1", run) == (
        {"pd": 1.0}, {"table1": "table1.json"})
    kept = _Folder(folder.saved["experiment 1"])
    assert phases._phase(_context(kept), "experiment 1", run) == (
        {"pd": 1.0}, {"table1": "table1.json"})
    assert len(calls) == 1  # the second was kept, not run


def test_what_an_older_version_kept_runs_the_phase_again():
    old = _Folder(({"pd": "an older form"}, {}))  # the bare pair written before typed phases
    value, _ = phases._phase(_context(old), "experiment 1", lambda: ({"pd": 2.0}, {}))
    assert value == {"pd": 2.0}
