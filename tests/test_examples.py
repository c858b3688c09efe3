"""The Examples sections of the faces' functions and classes run as doctests; the main entry points have them."""

import doctest
import importlib
import inspect
import io
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: Folder -> the dotted name it is installed as (setup.py's package_dir).
TOPS = {"scara_cosim": "scara_cosim", "analysis": "scara_cosim.analysis"}
FACES = sorted(".".join([name, *p.parent.relative_to(ROOT / top).parts])
               for top, name in TOPS.items() for p in (ROOT / top).rglob("__init__.py"))
#: What a user meets first on each face: each has an Examples and a See Also section.
ENTRY_POINTS = (
    "scara_cosim.model.nominal_parameters", "scara_cosim.model.fp_ceiling",
    "scara_cosim.model.forward_kinematics", "scara_cosim.model.FlowerTrajectory",
    "scara_cosim.control.make_controller", "scara_cosim.control.resolve_controller",
    "scara_cosim.fmi.fmu_path", "scara_cosim.fmi.resolve_fmu", "scara_cosim.fmi.Plant",
    "scara_cosim.sim.simulate", "scara_cosim.sim.Master", "scara_cosim.sim.tracking_metrics",
    "scara_cosim.engine.Engine",
    "scara_cosim.study.experiment", "scara_cosim.study.run_tasks",
    "scara_cosim.study.run_experiment", "scara_cosim.study.search_fp",
    "scara_cosim.study.study_specs", "scara_cosim.sweep.parse_spec",
    "scara_cosim.report.to_markdown",
    "scara_cosim.tune.parse_tune_spec", "scara_cosim.analysis.analyse_surface",
    "scara_cosim.analysis.controller_poles", "scara_cosim.analysis.linearisation_points",
    "scara_cosim.analysis.sampled.zoh", "scara_cosim.analysis.forensics.parse_rows",
    "scara_cosim.load_results",
)


def _defining_modules() -> list[str]:
    """The modules that define the functions and classes the faces list."""
    found = set()
    for package in FACES:
        face = importlib.import_module(package)
        for name in face.__all__:
            obj = getattr(face, name)
            obj = inspect.unwrap(obj) if callable(obj) else obj
            if inspect.isfunction(obj) or inspect.isclass(obj):
                found.add(obj.__module__)
    return sorted(found)


def _run(tests: list[doctest.DocTest]) -> str:
    """Every failure of the examples as doctest reports it ("" when they all pass)."""
    out = io.StringIO()
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for test in tests:
        runner.run(test, out=out.write)
    return out.getvalue()


@pytest.mark.parametrize("module", _defining_modules())
def test_the_examples_of_the_faces_run(module):
    tests = [t for t in doctest.DocTestFinder().find(importlib.import_module(module))
             if t.examples]
    assert _run(tests) == ""


@pytest.mark.parametrize("dotted", ENTRY_POINTS)
def test_an_entry_point_has_examples_and_see_also(dotted):
    package, name = dotted.rsplit(".", 1)
    obj = getattr(importlib.import_module(package), name)
    doc = inspect.getdoc(obj) or ""
    for section in ("See Also", "Examples"):
        assert f"\n{section}\n{'-' * len(section)}\n" in doc, (dotted, section)
    assert doctest.DocTestParser().get_examples(doc), dotted


def test_a_failing_example_is_reported():
    """The runner the tests use sees a wrong expected value (doctest, not a silent pass)."""
    def wrong():
        """An example whose expected value is wrong.

        >>> 1 + 1
        3
        """
    [test] = doctest.DocTestFinder().find(wrong, "wrong", globs={})
    assert "Expected:\n    3\nGot:\n    2" in _run([test])
