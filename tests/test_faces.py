"""The packages' faces: short curated lists that jedi and mypy follow to each definition, lazy where start-up needs it."""

import ast
import importlib
import inspect
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: Folder -> the dotted name it is installed as (setup.py's package_dir).
TOPS = {"scara_cosim": "scara_cosim", "analysis": "scara_cosim.analysis"}
FACES = sorted(".".join([name, *p.parent.relative_to(ROOT / top).parts])
               for top, name in TOPS.items() for p in (ROOT / top).rglob("__init__.py"))
#: More names than this and a face is again every name of its modules.
MAX_FACE = 25


def _folder(package: str) -> Path:
    top, *rest = package.split(".")
    if package.startswith("scara_cosim.analysis"):
        return ROOT.joinpath("analysis", *rest[1:])
    return ROOT.joinpath(top, *rest)


def _stub_all(package: str) -> list[str] | None:
    """The ``__all__`` literal of a lazy face's stub, or None for an eager face."""
    stub = _folder(package) / "__init__.pyi"
    if not stub.exists():
        return None
    for node in ast.parse(stub.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Assign) and node.targets[0].id == "__all__":
            return ast.literal_eval(node.value)
    raise AssertionError(f"{stub} has no __all__")


@pytest.mark.parametrize("package", FACES)
def test_a_face_is_a_short_list_and_every_name_on_it_loads(package):
    face = importlib.import_module(package)
    names = face.__all__
    assert len(names) == len(set(names)) and 0 < len(names) <= MAX_FACE, names
    if _stub_all(package) is not None:  # lazy: the stub is the list, lazy_loader its reader
        assert sorted(_stub_all(package)) == sorted(names)
    star: dict = {}
    exec(f"from {package} import *", star)
    assert sorted(set(star) - {"__builtins__"}) == sorted(names)
    assert all(not isinstance(getattr(face, n), type(sys)) or hasattr(getattr(face, n), "__path__")
               for n in names), "a face names modules only when they are subpackages"


def test_an_unknown_name_is_an_attribute_error_naming_it():
    import scara_cosim.sim as sim

    with pytest.raises(AttributeError, match="simulat"):
        sim.simulat  # noqa: B018


def test_a_lazy_face_loads_only_the_module_of_the_name_asked_for():
    """A run asks the sim face for simulate: the compiled loop (numba) stays unloaded, and a
    Dask worker's run code (sweep.execute) does not bring the sweep's store (pandas)."""
    code = ("import sys, scara_cosim.sim as s; before = 'scara_cosim.sim.master' in sys.modules; "
            "s.simulate; print(before, 'scara_cosim.sim.master' in sys.modules, "
            "'scara_cosim.sim.compiled' in sys.modules, 'numba' in sys.modules); "
            "import scara_cosim.sweep.execute; print('pandas' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                          timeout=60)
    assert done.stdout.split() == ["False", "True", "False", "False", "False"], done.stderr


@pytest.fixture(scope="module")
def installed_tree(tmp_path_factory) -> Path:
    """The sources laid out as installed (``analysis/`` as ``scara_cosim/analysis``), by
    symlinks: tools that read files, not the editable install's finder, see that layout."""
    root = tmp_path_factory.mktemp("installed")
    (root / "scara_cosim").mkdir()
    for entry in (ROOT / "scara_cosim").iterdir():
        if entry.name not in ("__pycache__", "analysis"):  # a copy's link to analysis/
            (root / "scara_cosim" / entry.name).symlink_to(entry)
    (root / "scara_cosim" / "analysis").symlink_to(ROOT / "analysis")
    return root


def jedi_definitions(root: Path, package: str, names: list[str]) -> dict[str, list]:
    """Where jedi's goto (imports followed) takes each ``from package import name``."""
    import jedi

    project = jedi.Project(root, sys_path=[str(root)], smart_sys_path=False)
    prefix = f"from {package} import "
    script = jedi.Script("".join(f"{prefix}{n}\n" for n in names), path=root / "probe.py",
                         project=project)
    return {n: script.goto(line, len(prefix) + 1, follow_imports=True)
            for line, n in enumerate(names, 1)}


def unfollowed(root: Path, package: str, names: list[str]) -> list[str]:
    """The names jedi cannot take past the face: no definition, or only the stub's line."""
    found = jedi_definitions(root, package, names)
    return [n for n, defs in found.items()
            if not defs or any(d.module_path is None or d.module_path.suffix == ".pyi"
                               for d in defs)]


def _home(obj, package: str, name: str) -> Path:
    """The file that defines a face's name, from the running object (a constant: the
    module the face takes it from)."""
    if inspect.ismodule(obj):
        return Path(obj.__file__)
    obj = inspect.unwrap(obj) if callable(obj) else obj  # lru_cache's wrapper, say
    if inspect.isclass(obj) or inspect.isfunction(obj):
        return Path(sys.modules[obj.__module__].__file__)
    stub = _folder(package) / "__init__.pyi"
    source = stub if stub.exists() else _folder(package) / "__init__.py"
    for node in ast.parse(source.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.ImportFrom) and name in [a.name for a in node.names]:
            module = node.module if node.level == 0 else f"{package}.{node.module}"
            if module in FACES:  # a face that re-exports another face's name
                return _home(obj, module, name)
            return Path(importlib.import_module(module).__file__)
    raise AssertionError(f"{package} does not import {name}")


@pytest.mark.slow
def test_jedi_follows_every_name_of_every_face_to_its_definition(installed_tree):
    wrong = []
    for package in FACES:
        face = importlib.import_module(package)
        for name, defs in jedi_definitions(installed_tree, package, face.__all__).items():
            home = _home(getattr(face, name), package, name).resolve()
            paths = {d.module_path.resolve() for d in defs if d.module_path is not None}
            if home not in paths or any(d.type == "module" for d in defs) != inspect.ismodule(
                    getattr(face, name)):
                wrong.append(f"{package}.{name}: {sorted(map(str, paths))} not {home}")
    assert wrong == []


def test_the_jedi_check_fails_for_a_face_name_jedi_cannot_follow(tmp_path):
    """A stub line ``from .mod import bad`` (no ``as bad``) does not re-export ``bad``
    (PEP 484): lazy_loader still serves it, but an editor does not find it."""
    package = tmp_path / "lazyface"
    package.mkdir()
    (package / "__init__.py").write_text(
        "import lazy_loader\n__getattr__, __dir__, __all__ = lazy_loader.attach_stub(__name__, __file__)\n")
    (package / "__init__.pyi").write_text(
        "from .mod import good as good\nfrom .mod import bad\n__all__ = ['good', 'bad']\n")
    (package / "mod.py").write_text("def good():\n    pass\n\n\ndef bad():\n    pass\n")
    assert unfollowed(tmp_path, "lazyface", ["good", "bad", "missing"]) == ["bad", "missing"]


@pytest.mark.slow
def test_mypy_passes_over_the_faces(installed_tree):
    """mypy, configured in pyproject.toml ([tool.mypy]), over every face and a typed use of
    their main entry points (tests/support/typed_use.py)."""
    (installed_tree / "typed_use.py").symlink_to(ROOT / "tests" / "support" / "typed_use.py")
    modules = [arg for package in FACES for arg in ("-m", package)]
    done = subprocess.run([sys.executable, "-m", "mypy", "--config-file",
                           str(ROOT / "pyproject.toml"), "--cache-dir",
                           str(ROOT / "build" / "mypy_cache"), *modules, "-m", "typed_use"],
                          cwd=installed_tree, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
