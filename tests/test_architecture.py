"""The architecture's rules: imports point down the layers, no import cycle, fmpy only in fmi/, small functions."""

import ast
import shutil

import pytest

from support import import_graph as ig

MODULES = ig.project_modules()
EDGES = ig.import_graph(MODULES)
MAX_FUNCTION_LINES = 80
MAX_MODULE_LINES = 500


def test_every_import_points_down_the_layers():
    assert ig.violations(EDGES, MODULES) == []


def test_other_packages_are_imported_through_their_faces():
    assert ig.face_violations(EDGES, MODULES) == []


def test_every_exemption_from_the_faces_is_still_needed():
    """An exemption whose import is gone would excuse the next one silently."""
    pairs = {(e.source, e.target) for e in EDGES}
    assert [pair for pair in ig.PAST_THE_FACE if pair not in pairs] == []


def test_an_import_past_a_face_fails_the_contract(tmp_path):
    root = _copy(tmp_path)
    _inject(root, "scara_cosim.analysis.linear.surface", "from scara_cosim.sim.master import simulate")
    modules = ig.project_modules(root)
    found = ig.face_violations(ig.import_graph(modules), modules)
    assert len(found) == 1 and "past the face of scara_cosim.sim" in found[0], found


def test_the_module_graph_has_no_cycle():
    assert ig.cycles(EDGES) == []


def test_only_the_fmi_adapter_imports_fmpy():
    outside = [(m, line) for m, line in ig.external_imports(MODULES, "fmpy")
               if ig.component_of(m) != "scara_cosim.fmi"]
    assert outside == []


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


@pytest.mark.parametrize("module, code, expected", [
    # The study calling into the analysis, as the study specs once did (lazily, in a function).
    ("scara_cosim.study.specs", "from scara_cosim.analysis.linear.surface import analyse_surface",
     "scara_cosim.study.specs imports scara_cosim.analysis.linear.surface, a higher layer"),
    ("scara_cosim.sim.master", "import scara_cosim.app.cli",
      "scara_cosim.sim.master imports scara_cosim.app.cli, a higher layer"),
    ("scara_cosim.control.base", "from scara_cosim.fmi import build",
     "scara_cosim.control.base imports scara_cosim.fmi.build, a sibling of the same layer"),
    ("scara_cosim.model.trajectory", "from .. import sim",
     "scara_cosim.model.trajectory imports scara_cosim.sim, a higher layer"),
])
def test_an_injected_upward_import_fails_the_contract(tmp_path, module, code, expected):
    root = _copy(tmp_path)
    _inject(root, module, code)
    modules = ig.project_modules(root)
    found = ig.violations(ig.import_graph(modules), modules)
    assert len(found) == 1 and expected in found[0], found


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
