"""Control layer: the controller interface, the control laws and their registry."""

from .base import *  # noqa: F401,F403  (the face: every public name of the two modules)
from .base import __all__ as _base_names
from .registry import *  # noqa: F401,F403
from .registry import __all__ as _registry_names

__all__ = [*_base_names, *_registry_names]
