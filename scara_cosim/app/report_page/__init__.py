"""The reproduction's report page: its data, its sections, the differences from the paper."""

from scara_cosim.faces import lazy_face

# The face: every name in the __all__ of this package's modules, loaded on first use.
__getattr__, __dir__ = lazy_face(__name__)
