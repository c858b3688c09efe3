"""The test suite itself: every test has a name of its own across modules, none leaves a link loop.

Its helpers (the packages beside the tests) open each file with a one-line summary, C
files too, and stay under 500 lines.
ruff keeps the rest (tests/test_lint.py): a name defined twice in one module (F811), a
``pytest.raises(Exception)`` (B017), a module without a docstring (D100).
"""

import ast
from collections import defaultdict
from pathlib import Path

TESTS = Path(__file__).resolve().parent
SOURCE_SUFFIXES = (".py", ".c", ".h")
MAX_HELPER_LINES = 500   # per Python module, as for the project's (tests/test_architecture.py)


def _modules(folder: Path) -> dict[str, ast.Module]:
    return {p.name: ast.parse(p.read_text(encoding="utf-8"), str(p))
            for p in sorted(folder.glob("test_*.py"))}


def duplicate_test_names(folder: Path) -> dict[str, list[str]]:
    """Test names defined in two modules: two different checks under one name in every
    report (ruff's F811 finds a name defined twice in one module)."""
    where = defaultdict(set)
    for name, tree in _modules(folder).items():
        scopes = [("", tree.body)] + [(f"{n.name}.", n.body) for n in tree.body
                                      if isinstance(n, ast.ClassDef)]
        for prefix, body in scopes:
            for node in body:
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and \
                        node.name.startswith("test"):
                    where[prefix + node.name].add(name)
    return {test: sorted(files) for test, files in where.items() if len(files) > 1}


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


def helper_packages(folder: Path) -> list[Path]:
    """The folders of ``folder`` that hold helpers (caches and hidden folders aside)."""
    return sorted(p for p in folder.iterdir()
                  if p.is_dir() and not p.name.startswith((".", "_")))


def _opens_with_one_line_summary(path: Path) -> bool:
    text = path.read_text(encoding="utf-8")
    if path.suffix in (".c", ".h"):
        first = text.split("\n", 1)[0]
        return first.startswith("/* ") and first.endswith(" */") and len(first) > 6
    tree = ast.parse(text, str(path))
    doc = ast.get_docstring(tree, clean=False)
    if doc is None or not text.startswith('"""'):
        return False
    lines = doc.split("\n")
    return bool(lines[0].strip()) and (len(lines) == 1 or lines[1].strip() == "")


def _helper_files(folder: Path):
    for package in helper_packages(folder):
        yield from (path for path in sorted(package.rglob("*"))
                    if path.suffix in SOURCE_SUFFIXES and "__pycache__" not in path.parts)


def unsummarised_helpers(folder: Path) -> list[str]:
    """Helper packages without an ``__init__.py``, and their files that do not open with a
    one-line docstring (a one-line comment for C)."""
    found = [f"{package.name}/ (no __init__.py)" for package in helper_packages(folder)
             if not (package / "__init__.py").is_file()]
    return found + [str(path.relative_to(folder)) for path in _helper_files(folder)
                    if not _opens_with_one_line_summary(path)]


def long_helpers(folder: Path) -> list[str]:
    """Helper Python modules longer than :data:`MAX_HELPER_LINES` lines."""
    return [str(path.relative_to(folder)) for path in _helper_files(folder)
            if path.suffix == ".py"
            and len(path.read_text(encoding="utf-8").splitlines()) > MAX_HELPER_LINES]


def test_no_two_tests_share_a_name():
    assert duplicate_test_names(TESTS) == {}


def test_the_suite_leaves_no_link_loop_in_the_repository():
    # the win64 tests' Wine prefix used to live in build/wine, with its drive Z: -> /
    assert links_out_to_an_ancestor(TESTS.parent) == []


def test_every_helper_says_what_it_is_for():
    assert unsummarised_helpers(TESTS) == []


def test_no_helper_module_is_longer_than_500_lines():
    assert long_helpers(TESTS) == []


def test_the_checks_find_what_they_look_for(tmp_path):
    (tmp_path / "test_a.py").write_text("def test_x():\n    pass\n\n\ndef test_y():\n    pass\n")
    (tmp_path / "test_b.py").write_text("class TestK:\n    def test_y(self):\n        pass\n\n"
                                        "def test_x():\n    pass\n")
    assert duplicate_test_names(tmp_path) == {"test_x": ["test_a.py", "test_b.py"]}
    (tmp_path / "build").mkdir()
    (tmp_path / "build" / "z:").symlink_to("/")
    (tmp_path / "build" / "ok").symlink_to(tmp_path / "test_a.py")
    assert links_out_to_an_ancestor(tmp_path) == [str(Path("build") / "z:")]


def test_the_layout_checks_find_what_they_look_for(tmp_path):
    (tmp_path / "helpers").mkdir()
    (tmp_path / "helpers" / "good.py").write_text('"""One line.\n\nMore after a blank line."""\n')
    (tmp_path / "helpers" / "run_on.py").write_text('"""A summary that runs\non to a second line."""\n')
    (tmp_path / "helpers" / "bare.py").write_text("import os\n")
    (tmp_path / "helpers" / "good.c").write_text("/* One line. */\n")
    (tmp_path / "helpers" / "bad.c").write_text("/*\n * No summary line.\n */\n")
    for name in ("long.py", "long.c"):   # the length limit is for Python modules only
        (tmp_path / "helpers" / name).write_text('"""Long."""\n' + "x = 1\n" * MAX_HELPER_LINES)
    (tmp_path / "__pycache__").mkdir()
    assert [p.name for p in helper_packages(tmp_path)] == ["helpers"]
    assert unsummarised_helpers(tmp_path) == [
        "helpers/ (no __init__.py)",
        *(str(Path("helpers") / name) for name in ("bad.c", "bare.py", "long.c", "run_on.py"))]
    assert long_helpers(tmp_path) == [str(Path("helpers") / "long.py")]
