"""The test suite itself: every test has a name of its own, and no test accepts any exception."""

import ast
from collections import defaultdict
from pathlib import Path

TESTS = Path(__file__).resolve().parent


def _modules(folder: Path) -> dict[str, ast.Module]:
    return {p.name: ast.parse(p.read_text(encoding="utf-8"), str(p))
            for p in sorted(folder.glob("test_*.py"))}


def duplicate_test_names(folder: Path) -> dict[str, list[str]]:
    """Test names defined more than once: twice in a module (the first never runs) or in
    two modules (two different checks under one name in every report)."""
    where = defaultdict(list)
    for name, tree in _modules(folder).items():
        scopes = [("", tree.body)] + [(f"{n.name}.", n.body) for n in tree.body
                                      if isinstance(n, ast.ClassDef)]
        for prefix, body in scopes:
            for node in body:
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and \
                        node.name.startswith("test"):
                    where[prefix + node.name].append(name)
    return {test: files for test, files in where.items() if len(files) > 1}


def catch_all_raises(folder: Path) -> list[str]:
    """``pytest.raises(Exception)`` and the like: they pass on any error, a typo included."""
    found = []
    for name, tree in _modules(folder).items():
        for node in ast.walk(tree):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                    and node.func.attr == "raises" and node.args
                    and isinstance(node.args[0], ast.Name)
                    and node.args[0].id in ("Exception", "BaseException")):
                found.append(f"{name}:{node.lineno}")
    return found


def test_no_two_tests_share_a_name():
    assert duplicate_test_names(TESTS) == {}


def test_no_test_accepts_any_exception():
    assert catch_all_raises(TESTS) == []


def test_the_checks_find_what_they_look_for(tmp_path):
    (tmp_path / "test_a.py").write_text(
        "import pytest\n\ndef test_x():\n    pass\n\n\ndef test_x():\n"
        "    with pytest.raises(Exception):\n        pass\n")
    (tmp_path / "test_b.py").write_text("class TestK:\n    def test_y(self):\n        pass\n\n"
                                        "def test_y():\n    pass\n")
    assert duplicate_test_names(tmp_path) == {"test_x": ["test_a.py", "test_a.py"]}
    assert catch_all_raises(tmp_path) == ["test_a.py:8"]
