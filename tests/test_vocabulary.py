"""One vocabulary for runs: every type that names a run, a setup, a search or a scan is in docs/architecture.md's table."""

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "architecture.md"
#: A class name that is about runs: "Run" as a word, or a setup, search or scan of runs.
ABOUT_RUNS = re.compile(r"(?:Run|Setup|Search|Scan)(?=[A-Z]|$)")


def _classes() -> dict[str, str]:
    found = {}
    for top in ("scara_cosim", "analysis"):
        for path in (ROOT / top).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
                    found[node.name] = str(path.relative_to(ROOT))
    return found


def _table(text: str) -> dict[str, str]:
    section = text.split("## One word for one thing: a run", 1)[1].split("\n## ", 1)[0]
    return dict(re.findall(r"^\| `(\w+)` \| `([\w.]+)` \|", section, re.M))


def test_every_type_about_runs_is_in_the_vocabulary_table():
    classes = _classes()
    about_runs = {name for name in classes if ABOUT_RUNS.search(name)}
    table = _table(PAGE.read_text(encoding="utf-8"))
    assert sorted(about_runs - set(table)) == []
    assert sorted(set(table) - about_runs) == []


def test_the_table_names_the_package_whose_face_exports_the_type():
    import importlib

    for name, package in _table(PAGE.read_text(encoding="utf-8")).items():
        assert name in importlib.import_module(package).__all__, (name, package)


def test_the_pattern_sees_the_old_names_as_runs():
    """The six names this table replaced would each have been caught."""
    for old in ("RunTask", "RunConfig", "RunSetup", "RunPoint", "ScanTask", "FpRun"):
        assert ABOUT_RUNS.search(old), old
