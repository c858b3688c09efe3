"""Tuning every controller on the same budget: the spec, the Optuna search on the engine, its results."""

from ..faces import lazy_face

# The face: every name in the __all__ of this package's modules, loaded on first use.
__getattr__, __dir__ = lazy_face(__name__)
