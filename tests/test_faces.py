"""The packages' faces: each re-exports exactly its modules' __all__, lazily, and refuses ambiguity."""

import importlib
import subprocess
import sys
from pathlib import Path

import pytest

from scara_cosim.faces import FaceError, declared_names, lazy_face

ROOT = Path(__file__).resolve().parent.parent
FACES = ("scara_cosim.model", "scara_cosim.control", "scara_cosim.fmi", "scara_cosim.sim",
         "scara_cosim.engine", "scara_cosim.study", "scara_cosim.sweep", "scara_cosim.tune",
         "scara_cosim.report",
         "scara_cosim.app", "scara_cosim.analysis", "scara_cosim.analysis.forensics",
         "scara_cosim.analysis.linear", "scara_cosim.analysis.poles",
         "scara_cosim.analysis.sampled", "scara_cosim.app.reproduction",
         "scara_cosim.app.report_page", "scara_cosim.app.export")
#: The faces that hold their subpackages' names too (lazy_face's ``merged``).
MERGED = {"scara_cosim.analysis": ("linear", "poles", "sampled"),
          "scara_cosim.app": ("cli", "reproduction", "report_page", "export")}


def _modules(package: str) -> list[str]:
    folder = Path(importlib.import_module(package).__file__).parent
    return [p.stem for p in sorted(folder.glob("*.py")) if not p.name.startswith("_")]


def test_every_package_has_a_face():
    packages = {".".join([name, *p.parent.relative_to(ROOT / top).parts])
                for top, name in (("scara_cosim", "scara_cosim"), ("analysis", "scara_cosim.analysis"))
                for p in (ROOT / top).rglob("__init__.py")}
    # the command line's package names its entry points explicitly
    assert packages - {"scara_cosim", "scara_cosim.app.cli"} == set(FACES)


@pytest.mark.parametrize("package", FACES)
def test_a_face_is_its_modules_all_and_the_same_objects(package):
    face = importlib.import_module(package)
    expected = {}
    names = _modules(package) + [f"{sub}.{m}" for sub in MERGED.get(package, ())
                                 for m in _modules(f"{package}.{sub}")]
    for name in names:
        module = importlib.import_module(f"{package}.{name}")
        expected.update({n: getattr(module, n) for n in module.__all__})
    folder = Path(face.__file__).parent
    expected.update({p.parent.name: importlib.import_module(f"{package}.{p.parent.name}")
                     for p in folder.glob("*/__init__.py")})
    assert sorted(face.__all__) == sorted(expected)
    assert all(getattr(face, n) is obj for n, obj in expected.items())
    star: dict = {}
    exec(f"from {package} import *", star)
    assert set(star) - {"__builtins__"} == set(expected)


def test_a_face_loads_nothing_until_a_name_is_asked_for():
    code = ("import sys, scara_cosim.sim as s; before = 'scara_cosim.sim.compiled' in sys.modules; "
            "s.simulate; print(before, 'scara_cosim.sim.master' in sys.modules, "
            "'scara_cosim.sim.compiled' in sys.modules, 'numba' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                          timeout=60)
    assert done.stdout.split() == ["False", "True", "False", "False"], done.stderr


def test_an_unknown_name_is_an_attribute_error_naming_it():
    import scara_cosim.sim as sim

    with pytest.raises(AttributeError, match="'scara_cosim.sim' has no attribute 'simulat'"):
        sim.simulat  # noqa: B018


def _package(tmp_path, files: dict[str, str]) -> str:
    folder = tmp_path / "facepkg"
    folder.mkdir()
    (folder / "__init__.py").write_text(
        "from scara_cosim.faces import lazy_face\n__getattr__, __dir__ = lazy_face(__name__)\n")
    for name, text in files.items():
        (folder / f"{name}.py").parent.mkdir(exist_ok=True)
        (folder / f"{name}.py").write_text(text)
    return "facepkg"


@pytest.fixture
def clean_facepkg(tmp_path, monkeypatch):
    """``facepkg`` importable from tmp_path for one test, then forgotten."""
    monkeypatch.syspath_prepend(str(tmp_path))
    yield
    for name in [m for m in sys.modules if m == "facepkg" or m.startswith("facepkg.")]:
        del sys.modules[name]


@pytest.mark.parametrize("files, message", [
    ({"a": "__all__ = ['x']\nx = 1\n", "b": "__all__ = ['x']\nx = 2\n"},
     "'x' is declared by both a and b"),
    ({"a": "__all__ = ['b']\nb = 1\n", "b": "__all__ = []\n"}, "a declares 'b', a module's name"),
    ({"a": "__all__ = ['x'] + ['y']\n"}, "__all__ must be a literal list of names"),
    ({"a": "x = 1\n"}, "declares no __all__"),
    ({"a": "__all__ = ['sub']\nsub = 1\n", "sub/__init__": '"""A subpackage."""\n'},
     "a declares 'sub', a subpackage's name"),
])
def test_an_ambiguous_or_unreadable_face_is_refused(tmp_path, clean_facepkg, files, message):
    package = _package(tmp_path, files)
    face = importlib.import_module(package)
    with pytest.raises(FaceError, match=message):
        face.x  # noqa: B018


def test_declared_names_reads_the_literal_without_running_the_module(tmp_path):
    module = tmp_path / "m.py"
    module.write_text('raise SystemExit("never run")\n__all__: list[str] = [\n    "a",\n    "b"]\n')
    assert declared_names(module) == ["a", "b"]


def test_lazy_face_answers_dir_with_its_names(tmp_path, clean_facepkg):
    face = importlib.import_module(_package(tmp_path, {"a": "__all__ = ['x']\nx = 1\n"}))
    assert "x" in dir(face) and face.x == 1 and callable(lazy_face)
