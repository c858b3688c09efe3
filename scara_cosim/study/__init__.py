"""Study layer: the paper's facts, its experiments, the FP search and the study's controllers."""

from ..faces import lazy_face

# The face: every name in the __all__ of this package's modules, loaded on first use.
__getattr__, __dir__ = lazy_face(__name__)
