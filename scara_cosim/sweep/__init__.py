"""Sweeps on Dask: Monte Carlo robustness and grids over many runs, stored in Parquet (docs/sweep.md).

Its names load on first use, so that a Dask worker, which needs only the run code
(:mod:`scara_cosim.sweep.execute`), never imports pandas, matplotlib or the report.
"""

from ..faces import lazy_face

# The face: every name in the __all__ of this package's modules, loaded on first use.
__getattr__, __dir__ = lazy_face(__name__)
