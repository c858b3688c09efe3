"""The one place that resolves a controller name (registry name or import path) and builds it."""

from __future__ import annotations

import importlib
import inspect
import multiprocessing
import os
from collections.abc import Mapping
from types import MappingProxyType

from .base import Controller, defines_law
from .joint_space import PD, InverseDynamics, PDFrictionCompensation
from .sliding_mode import SlidingModeDynamic, TaskSpaceSlidingMode

__all__ = ["CONTROLLERS", "ControllerError", "is_import_path", "is_fmu_path", "resolve_controller",
           "make_controller", "controller_label"]


#: Controller classes by registry name (read-only).
CONTROLLERS = MappingProxyType({
    cls.name: cls
    for cls in (PD, PDFrictionCompensation, InverseDynamics, SlidingModeDynamic,
                TaskSpaceSlidingMode)
})

_FORM = "'package.module:ClassName'"


class ControllerError(ValueError):
    """A controller name that does not resolve, or gains its constructor does not accept."""


def is_import_path(name: object) -> bool:
    """Whether ``name`` is an import path ``package.module:ClassName`` (not a registry name)."""
    return isinstance(name, str) and ":" in name


def is_fmu_path(name: object) -> bool:
    """Whether ``name`` names a controller FMU: a path ending in ``.fmu`` (any case).

    Such a controller is a :class:`scara_cosim.sim.FmuController` (this layer knows no
    FMI); the study, the sweeps and the command line take it wherever they take
    a registry name.
    """
    return isinstance(name, str) and name.lower().endswith(".fmu")


def _where() -> str:
    """Which process failed, when it is a worker: it imports the module anew."""
    if multiprocessing.parent_process() is None:
        return ""
    return (f" (in worker process {os.getpid()}: each worker imports the module again, so it "
            "must be importable there too, not only defined in the parent)")


def _import(path: str) -> object:
    module_name, _, attr = path.partition(":")
    parts = attr.split(".")
    if not (all(p.isidentifier() for p in module_name.split("."))
            and all(p.isidentifier() for p in parts)):
        raise ControllerError(f"controller {path!r} is not an import path {_FORM}")
    try:
        obj = importlib.import_module(module_name)
    except Exception as exc:  # any failure of the user's module, reported with its path
        raise ControllerError(
            f"controller {path!r}: cannot import module {module_name!r}: "
            f"{type(exc).__name__}: {exc}{_where()}. The module must be installed or on the "
            "import path (PYTHONPATH) of every process that runs the controller") from exc
    for part in parts:
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise ControllerError(
                f"controller {path!r}: module {module_name!r} has no attribute {attr!r}"
                f"{_where()}; it defines the Controller subclasses {_defined(obj)}") from None
    return obj


def _defined(namespace: object) -> list[str]:
    """Names of the concrete Controller subclasses in a module or class, for a hint."""
    return sorted(n for n, v in vars(namespace).items() if isinstance(v, type)
                  and issubclass(v, Controller) and not inspect.isabstract(v)
                  and defines_law(v))


def resolve_controller(name: str) -> type[Controller]:
    """The controller class a name stands for: a registry name or an import path.

    This is the single resolver of controller names: the study specs, the CLI and every
    spec that names a controller call it (directly or through :func:`make_controller`).

    Parameters
    ----------
    name : str
        A key of :data:`CONTROLLERS` (``"pd"``), or ``"package.module:ClassName"`` naming a
        concrete :class:`~scara_cosim.control.base.Controller` subclass in an importable
        module (installed, or on ``PYTHONPATH``; worker processes import it again).

    Raises
    ------
    ControllerError
        For an unknown registry name, a malformed path, a module that does not import
        (the message has the path and the import error), a missing attribute, or an
        object that is not a concrete Controller subclass.

    See Also
    --------
    make_controller : an instance of the class, with its gains.

    Examples
    --------
    >>> from scara_cosim.control import resolve_controller
    >>> resolve_controller("pd")
    <class 'scara_cosim.control.joint_space.PD'>
    >>> resolve_controller("scara_cosim.control.joint_space:PD") is resolve_controller("pd")
    True
    """
    if is_fmu_path(name):
        raise ControllerError(f"controller {name!r} is a controller FMU: "
                              "scara_cosim.sim.FmuController runs it, not this resolver "
                              "of Python controllers")
    if not is_import_path(name):
        try:
            return CONTROLLERS[name]
        except (KeyError, TypeError):
            raise ControllerError(
                f"unknown controller {name!r}; choose one of {sorted(CONTROLLERS)} or give "
                f"an import path {_FORM}") from None
    obj = _import(name)
    if not (isinstance(obj, type) and issubclass(obj, Controller)):
        what = f"the class {obj.__qualname__}" if isinstance(obj, type) else \
            f"a {type(obj).__name__}"
        raise ControllerError(f"controller {name!r} is {what}, not a subclass of "
                              "scara_cosim.control.base.Controller")
    if inspect.isabstract(obj):
        raise ControllerError(f"controller {name!r} is abstract: it does not implement "
                              f"{', '.join(sorted(obj.__abstractmethods__))}")
    if not defines_law(obj):
        raise ControllerError(f"controller {name!r} is abstract: it does not implement "
                              "torque and sets no law")
    return obj


def _check_arguments(name: str, cls: type, gains: Mapping[str, object]) -> None:
    try:
        params = inspect.signature(cls).parameters.values()
    except (TypeError, ValueError):  # no signature to read (e.g. a C extension type)
        return
    if any(p.kind is p.VAR_KEYWORD for p in params):
        return
    accepted = sorted(p.name for p in params
                      if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY))
    unknown = sorted(set(gains) - set(accepted))
    if unknown:
        raise ControllerError(
            f"controller {name!r} takes no argument {', '.join(map(repr, unknown))}; "
            f"it takes {accepted}")
    missing = [p.name for p in params if p.default is p.empty
               and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) and p.name not in gains]
    if missing:
        raise ControllerError(f"controller {name!r} needs the argument(s) {missing}")


def make_controller(name: str, **gains) -> Controller:
    """Build the controller ``name`` stands for, with the given keyword gains.

    Parameters
    ----------
    name : str
        A registry name or an import path, as :func:`resolve_controller`.
    **gains
        Constructor arguments (gains, ``params`` for model-based controllers); omitted
        ones keep the controller's defaults (the paper's for the registered laws).

    Raises
    ------
    ControllerError
        A :class:`ValueError`: for a name that does not resolve, an argument the
        constructor does not take (the message names it and the accepted ones), or a
        constructor that rejects a value (the message has its reason).

    See Also
    --------
    resolve_controller : the class a name stands for.
    CONTROLLERS : the registry's names and classes.
    scara_cosim.sim.simulate : runs the controller on the plant FMU.

    Examples
    --------
    >>> from scara_cosim.control import make_controller
    >>> make_controller("pd")
    PD(kp=(40.0, 40.0), kv=(10.0, 10.0))
    >>> make_controller("pd", kp=60.0)
    PD(kp=(60.0, 60.0), kv=(10.0, 10.0))
    """
    cls = resolve_controller(name)
    _check_arguments(name, cls, gains)
    try:
        return cls(**gains)
    except Exception as exc:  # a gain out of range, or any failure of a user's constructor
        reason = str(exc) if isinstance(exc, ValueError) else f"{type(exc).__name__}: {exc}"
        raise ControllerError(f"controller {name!r}: {reason}") from exc


def controller_label(name: str) -> str:
    """How tables and figures name a law: its class's ``label``, else the class name."""
    cls = resolve_controller(name)
    label = getattr(cls, "label", "")
    return label if isinstance(label, str) and label else cls.__name__
