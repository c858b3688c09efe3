"""The architecture's rules the standard tools do not keep: every module in a layer, no import cycle, small functions.

import-linter keeps the layers and "only fmi imports fmpy" (tests/test_lint.py).
"""

import ast
import shutil

import pytest

from tools import import_graph as ig

MODULES = ig.project_modules()
EDGES = ig.import_graph(MODULES)
MAX_FUNCTION_LINES = 80
MAX_MODULE_LINES = 500


def test_every_module_belongs_to_a_layer():
    """import-linter checks the layers it is told of; a new package must join one. The
    root package sits above every layer, out of the contract: no module imports it."""
    assert [m for m in MODULES if ig.component_of(m) is None] == []
    assert [e for e in EDGES if e.target == "scara_cosim"] == []


def test_the_module_graph_has_no_cycle():
    assert ig.cycles(EDGES) == []


def test_the_graph_sees_imports_inside_functions():
    """reproduce imports its pipeline inside its handler alone: that edge must be in the graph."""
    assert ig.Import("scara_cosim.app.cli.reproduce", "scara_cosim.app.reproduction.phases", 0) in {
        ig.Import(e.source, e.target, 0) for e in EDGES}


def _copy(tmp_path):
    for package in ig.PACKAGES:
        shutil.copytree(ig.ROOT / package, tmp_path / package,
                        ignore=shutil.ignore_patterns("__pycache__"))
    return tmp_path


def _inject(root, module, code):
    path = ig.project_modules(root)[module]
    path.write_text(path.read_text() + f"\n\ndef _injected():\n    {code}\n")


def test_an_injected_cycle_fails_the_contract(tmp_path):
    """Within one layer any direction is allowed, but not both: trajectory imports kinematics."""
    root = _copy(tmp_path)
    _inject(root, "scara_cosim.model.kinematics", "from .trajectory import COLUMNS")
    modules = ig.project_modules(root)
    edges = ig.import_graph(modules)
    assert ig.violations(edges, modules) == []
    assert ig.cycles(edges) == [["scara_cosim.model.kinematics", "scara_cosim.model.trajectory"]]


def test_a_module_outside_the_layers_fails_the_contract(tmp_path):
    root = _copy(tmp_path)
    (root / "scara_cosim" / "loose.py").write_text('"""Belongs nowhere."""\n')
    modules = ig.project_modules(root)
    assert ig.violations(ig.import_graph(modules), modules) == [
        f"scara_cosim.loose ({root / 'scara_cosim' / 'loose.py'}) belongs to no layer"]


def _functions(tree):
    return [n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]


@pytest.mark.parametrize("module", sorted(MODULES))
def test_functions_and_modules_stay_small(module):
    text = MODULES[module].read_text(encoding="utf-8")
    assert len(text.splitlines()) <= MAX_MODULE_LINES
    long = {f.name: f.end_lineno - f.lineno + 1 for f in _functions(ast.parse(text))
            if f.end_lineno - f.lineno + 1 > MAX_FUNCTION_LINES}
    assert long == {}
