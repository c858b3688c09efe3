"""The packages' faces: short curated lists, each name loading, lazy where start-up needs it."""

import ast
import importlib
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
