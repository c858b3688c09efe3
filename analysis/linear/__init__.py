"""Linear analysis: the sliding surface, the closed loop as python-control blocks, frozen-time poles, poles against FP."""

from scara_cosim.faces import lazy_face

# The face: every name in the __all__ of this package's modules, loaded on first use.
__getattr__, __dir__ = lazy_face(__name__)
