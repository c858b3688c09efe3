"""A package's public face: every public name of its modules, each module loaded on first use.

A package's ``__init__`` calls :func:`lazy_face` and re-exports what its modules declare
in ``__all__``, so other packages import ``from scara_cosim.sim import simulate``, never a
module inside another package (tests/test_architecture.py). The face is lazy because a
Dask worker, ``--help`` and a single run must not pay for modules they never touch (numba,
matplotlib, pandas, python-control): nothing is read before a name is asked for.
"""

from __future__ import annotations

import ast
import re
import sys
from collections.abc import Callable
from importlib import import_module
from pathlib import Path

__all__ = ["FaceError", "lazy_face", "declared_names"]


class FaceError(ImportError):
    """A package's modules declare their names in a way a face cannot read, or twice."""


#: A module's ``__all__`` assignment at the start of a line; its literal follows.
_ALL = re.compile(r"^__all__\s*(?::[^=\n]*)?=\s*", re.MULTILINE)


def declared_names(path: Path) -> list[str]:
    """The literal ``__all__`` of a module's source, read without importing or parsing it.

    Only the literal itself is evaluated (parsing every module of a package would cost a
    run's start-up some 100 ms).

    Raises
    ------
    FaceError
        If the module has no ``__all__`` or it is not a literal list of strings.
    """
    text = path.read_text(encoding="utf-8")
    found = _ALL.search(text)
    if found is None:
        raise FaceError(f"{path} declares no __all__")
    start = found.end()
    close = {"[": "]", "(": ")"}.get(text[start:start + 1])
    end = text.find(close, start) + 1 if close else 0
    rest = text[end:].split("\n", 1)[0].split("#", 1)[0]
    try:
        names = ast.literal_eval(text[start:end]) if end > start and not rest.strip() else None
    except (ValueError, SyntaxError):
        names = None
    if not isinstance(names, (list, tuple)) or not all(isinstance(n, str) for n in names):
        raise FaceError(f"{path}: __all__ must be a literal list of names")
    return list(names)


def _homes(package: str, merged: tuple[str, ...] = ()) -> dict[str, str]:
    """Public name -> the module of ``package`` that defines it, for every public module
    (those of the ``merged`` subpackages too, as "sub.module"); a subpackage's name -> ""
    (the name is the subpackage)."""
    folder = Path(sys.modules[package].__file__).parent
    modules = [p for p in sorted(folder.glob("*.py")) if not p.name.startswith("_")]
    homes: dict[str, str] = {}
    found = [(p, p.stem) for p in modules]
    for sub in merged:
        found += [(p, f"{sub}.{p.stem}") for p in sorted((folder / sub).glob("*.py"))
                  if not p.name.startswith("_")]
    for path, home in found:
        for name in declared_names(path):
            if name in {m.stem for m in modules}:
                # ``from package import that`` would then mean the name, not the module
                raise FaceError(f"{package}: {path.stem} declares {name!r}, a module's name")
            if name in homes:
                raise FaceError(f"{package}: {name!r} is declared by both "
                                f"{homes[name]} and {home}")
            homes[name] = home
    for sub in sorted(p.parent.name for p in folder.glob("*/__init__.py")):
        if sub in homes:
            raise FaceError(f"{package}: {homes[sub]} declares {sub!r}, a subpackage's name")
        homes[sub] = ""  # the subpackage itself, with a face of its own
    return homes


def lazy_face(package: str, merged: tuple[str, ...] = ()
              ) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of ``package``'s face.

    A subpackage is one name of this face (``scara_cosim.analysis.forensics``) and keeps a face of its
    own for its names. ``__all__`` is answered by ``__getattr__`` too, so that
    ``from package import *`` and the docs checks see every name.
    """
    found: dict[str, str] = {}

    def homes() -> dict[str, str]:
        if not found:
            found.update(_homes(package, merged))
        return found

    def __getattr__(name: str) -> object:
        if name == "__all__":
            return list(homes())
        if name not in homes():
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        home = homes()[name]
        value = (getattr(import_module(f"{package}.{home}"), name) if home
                 else import_module(f"{package}.{name}"))
        setattr(sys.modules[package], name, value)  # the next lookup is a plain attribute
        return value

    def __dir__() -> list[str]:
        return sorted(set(homes()) | set(vars(sys.modules[package])))

    return __getattr__, __dir__
