"""Batches of runs on Dask: the cluster connection, what each worker keeps, progress lines (docs/sweep.md)."""

from ..faces import lazy_face

# The face: every name in the __all__ of this package's modules, loaded on first use.
__getattr__, __dir__ = lazy_face(__name__)
