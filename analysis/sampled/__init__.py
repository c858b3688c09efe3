"""The sampled-data analysis: the ZOH loop, its dt and FP limits and margins, the runs that check them, sampled.json."""

from scara_cosim.faces import lazy_face

# The face: every name in the __all__ of this package's modules, loaded on first use.
__getattr__, __dir__ = lazy_face(__name__)
