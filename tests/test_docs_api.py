"""docs/api.md's signatures and list of subpackages are the code's (a planted mismatch fails)."""

from pathlib import Path

import pytest

import scara_cosim
from scara_cosim.study.experiments import ALL_CONTROLLERS

from support.docs_check import (check_api_signatures, check_api_subpackages, page_namespace)

API = Path(__file__).resolve().parent.parent / "docs" / "api.md"


@pytest.fixture(scope="module")
def page():
    return API.read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def namespace(page):
    return page_namespace(page)


def _planted(page, old, new):
    assert page.count(old) == 1, f"docs/api.md no longer has {old!r} once"
    return page.replace(old, new)


def test_api_signatures_are_the_codes(page, namespace):
    assert check_api_signatures(page, namespace) == []


def test_api_subpackages_are_the_packages(page):
    assert check_api_subpackages(page, scara_cosim) == []


@pytest.mark.parametrize("old, new, expected", [
    # a parameter dropped
    ("stepper=\"auto\",\nlog_variables=())`\nreturns", "stepper=\"auto\")`\nreturns",
     "`run_experiment(number, controllers=ALL_CONTROLLERS, *, fp=None, quick=False, dt=1e-3, "
     "workers=2, progress=None, fmu=None, engine=None, scheduler=None, stepper=\"auto\")` in "
     "docs/api.md, but the "
     f"code has `run_experiment(number, controllers={ALL_CONTROLLERS!r}, *, "
     "fp=None, quick=False, dt=0.001, workers=2, progress=None, fmu=None, engine=None, "
     "scheduler=None, stepper='auto', log_variables=())`: 11 parameters documented, 12 in "
     "the code"),
    # keyword-only documented as positional
    ("`search_all(controllers, *, workers=2,", "`search_all(controllers, workers=2,",
     "is positional or keyword in the doc, keyword-only in the code"),
    # a wrong default
    ("q0=(0, 0),", "q0=(0, 1),", "q0 defaults to (0, 1) ((0, 1)) in the doc, (0.0, 0.0) in the code"),
    # a renamed parameter
    ("`register_fmu(fmu)`", "`register_fmu(path)`", "parameter 'path' is 'fmu' in the code"),
    # a default by name that is not the code's
    ("controllers=ALL_CONTROLLERS", "controllers=PAPER_CONTROLLERS", "controllers defaults to"),
    # a missing default
    ("`ToleranceCriterion(tolerated_error=0.1)`", "`ToleranceCriterion(tolerated_error)`",
     "tolerated_error has no default in the doc"),
    # a method's extra keyword dropped
    ("*args, retries=2, lost=None)`", "*args, lost=None)`",
     "4 parameters documented, 5 in the code"),
    # a function that does not exist
    ("`scara_cosim.sim.tracking_metrics(", "`scara_cosim.sim.track_metrics(",
     "`scara_cosim.sim.track_metrics(t, ex, ey, tau=None)` in docs/api.md names nothing"),
    # a call the signature refuses
    ("`built_fmu(3)`", "`built_fmu(3, 4, 5)`", "`built_fmu(3, 4, 5)` in docs/api.md is not a valid call"),
])
def test_planted_signature_mismatch_fails(page, namespace, old, new, expected):
    problems = check_api_signatures(_planted(page, old, new), namespace)
    assert len(problems) == 1 and expected in problems[0], problems


def test_planted_subpackage_mismatch_fails(page):
    wrong = _planted(page, "`sim`, `engine`, `study`, `sweep`,", "`sim`, `study`, `plots`,")
    assert check_api_subpackages(wrong, scara_cosim) == [
        "docs/api.md lists `plots`, which is no subpackage of scara_cosim",
        "docs/api.md does not list the subpackage `engine` of scara_cosim",
        "docs/api.md does not list the subpackage `sweep` of scara_cosim"]


def _example_imports(text: str) -> list[tuple[str, str]]:
    """(module, name) of each ``from project_module import name`` in the page's ```python blocks."""
    import ast
    import re

    found = []
    for block in re.findall(r"```python\n(.*?)```", text, re.S):
        for node in ast.walk(ast.parse(block)):
            if (isinstance(node, ast.ImportFrom) and node.level == 0 and node.module
                    and node.module.split(".")[0] == "scara_cosim"):
                found += [(node.module, a.name) for a in node.names]
    return found


def _off_the_face(text: str) -> list[str]:
    """The names an example takes from a package's face that the face does not list."""
    import importlib

    return [f"{m}.{n}" for m, n in _example_imports(text)
            if hasattr(module := importlib.import_module(m), "__path__")
            and n not in module.__all__]


DOC_PAGES = sorted((API.parent).glob("*.md")) + [API.parent.parent / "README.md"]


@pytest.mark.parametrize("page_path", DOC_PAGES, ids=lambda p: p.name)
def test_the_docs_examples_take_from_a_face_only_its_names(page_path):
    """A face lists the names a user needs; any other comes from its module (the examples
    of pages no test runs would otherwise drift unseen)."""
    assert _off_the_face(page_path.read_text(encoding="utf-8")) == []


def test_an_example_taking_a_name_a_face_does_not_list_is_found(page):
    planted = _planted(page, "from scara_cosim.fmi import built_fmu, fmu_path",
                       "from scara_cosim.fmi import FMU_FILES, built_fmu, fmu_path")
    assert _off_the_face(planted) == ["scara_cosim.fmi.FMU_FILES"]
