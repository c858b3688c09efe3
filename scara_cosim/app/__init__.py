"""Application layer: the command line and the reproduce pipeline with its report."""

from ..faces import lazy_face

# The face: every name in the __all__ of this package's modules, loaded on first use.
__getattr__, __dir__ = lazy_face(__name__, ("cli", "reproduction", "report_page", "export"))
