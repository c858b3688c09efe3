"""FMI layer: locating and building the FMU, and its co-simulation and model-exchange adapters."""

from ..faces import lazy_face

# The face: every name in the __all__ of this package's modules, loaded on first use.
__getattr__, __dir__ = lazy_face(__name__)
