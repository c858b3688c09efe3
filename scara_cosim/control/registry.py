"""The registry of control laws by name, and building one with keyword gains."""

from __future__ import annotations

import inspect
from types import MappingProxyType

from .base import Controller
from .joint_space import PD, InverseDynamics, PDFrictionCompensation
from .sliding_mode import SlidingModeDynamic, TaskSpaceSlidingMode

__all__ = ["CONTROLLERS", "make_controller"]


#: Controller classes by registry name (read-only).
CONTROLLERS = MappingProxyType({
    cls.name: cls
    for cls in (PD, PDFrictionCompensation, InverseDynamics, SlidingModeDynamic,
                TaskSpaceSlidingMode)
})


def make_controller(name: str, **gains) -> Controller:
    """Build the controller registered as ``name`` with the given keyword gains.

    Parameters
    ----------
    name : str
        A key of :data:`CONTROLLERS`.
    **gains
        Constructor arguments (gains, ``params`` for model-based controllers); omitted
        ones keep the paper's defaults.

    Raises
    ------
    ValueError
        For an unknown name, an argument the controller does not take, or a bad gain;
        the message names it.
    """
    try:
        cls = CONTROLLERS[name]
    except KeyError:
        raise ValueError(
            f"unknown controller {name!r}; choose one of {sorted(CONTROLLERS)}"
        ) from None
    accepted = set(inspect.signature(cls).parameters)
    unknown = sorted(set(gains) - accepted)
    if unknown:
        raise ValueError(
            f"controller {name!r} takes no argument {unknown[0]!r}; it takes {sorted(accepted)}"
        )
    return cls(**gains)
