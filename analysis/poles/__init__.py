"""The pole analysis: the loops as engine tasks, the whole analysis, poles.json, its figures and section."""

from scara_cosim.faces import lazy_face

# The face: every name in the __all__ of this package's modules, loaded on first use.
__getattr__, __dir__ = lazy_face(__name__)
