"""The test suite itself: every test has a name of its own, no test accepts any exception, none leaves a link loop."""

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


def links_out_to_an_ancestor(root: Path) -> list[str]:
    """Links under ``root`` (``.git`` and ``.venv`` aside) that point at ``root`` or a folder
    above it: a walk that follows links, as setuptools' package discovery does for
    ``pip install -e .``, never ends there."""
    root = root.resolve()
    found = []
    for path in root.rglob("*"):
        if path.is_symlink() and path.relative_to(root).parts[0] not in (".git", ".venv"):
            target = path.resolve()
            if target.is_dir() and (target == root or target in root.parents):
                found.append(str(path.relative_to(root)))
    return found


def test_no_two_tests_share_a_name():
    assert duplicate_test_names(TESTS) == {}


def test_no_test_accepts_any_exception():
    assert catch_all_raises(TESTS) == []


def test_the_suite_leaves_no_link_loop_in_the_repository():
    # the win64 tests' Wine prefix used to live in build/wine, with its drive Z: -> /
    assert links_out_to_an_ancestor(TESTS.parent) == []


def test_the_checks_find_what_they_look_for(tmp_path):
    (tmp_path / "test_a.py").write_text(
        "import pytest\n\ndef test_x():\n    pass\n\n\ndef test_x():\n"
        "    with pytest.raises(Exception):\n        pass\n")
    (tmp_path / "test_b.py").write_text("class TestK:\n    def test_y(self):\n        pass\n\n"
                                        "def test_y():\n    pass\n")
    assert duplicate_test_names(tmp_path) == {"test_x": ["test_a.py", "test_a.py"]}
    assert catch_all_raises(tmp_path) == ["test_a.py:8"]
    (tmp_path / "build").mkdir()
    (tmp_path / "build" / "z:").symlink_to("/")
    (tmp_path / "build" / "ok").symlink_to(tmp_path / "test_a.py")
    assert links_out_to_an_ancestor(tmp_path) == [str(Path("build") / "z:")]
