"""The analysis beside the time domain: sliding surface, linearised loops, poles against FP, settings; the forensics below."""

from scara_cosim.faces import lazy_face

# The face: every name in the __all__ of this package's modules, loaded on first use.
__getattr__, __dir__ = lazy_face(__name__, ("linear", "poles", "sampled"))
