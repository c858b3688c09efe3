"""Simulation layer: the fixed-step co-simulation master, its signal log and the metrics."""

from ..faces import lazy_face

# The face: every name in the __all__ of this package's modules, loaded on first use.
__getattr__, __dir__ = lazy_face(__name__)
