"""The analysis's fixed settings: the full and quick run sizes, the finite-difference step, the quick forensics' run length."""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

__all__ = ["FULL_SIZES", "QUICK_SIZES", "analysis_sizes", "DIFFERENCE_STEP", "RICHARDSON",
           "FORENSICS_QUICK_T_END"]

#: Linearisation points, FP grid values and bisection tolerance in FP of the full analysis.
FULL_SIZES = MappingProxyType({"n_points": 48, "n_fp": 16, "tol": 0.1})
#: The same of the quick analysis (``--quick``).
QUICK_SIZES = MappingProxyType({"n_points": 24, "n_fp": 6, "tol": 0.5})


def analysis_sizes(quick: bool) -> Mapping[str, float]:
    """The sizes of the quick or the full analysis."""
    return QUICK_SIZES if quick else FULL_SIZES


#: Forward-difference step of ``control.linearize``.
DIFFERENCE_STEP = 1e-7

#: Whether the Jacobian combines the steps h and h/2 as ``2 A(h/2) - A(h)``: the reaching
#: law's curvature jumps at s = 0, where every linearisation point sits, so a plain forward
#: difference is off by ``li h / beta`` relative; the extrapolation removes that error.
RICHARDSON = True

#: Run length of ``forensics --quick`` (experiment 2's scan: FP from this time, twice as
#: long): enough to run every hypothesis and fit, far too short to compare with the paper.
#: Kept here, beside the other sizes, so that the command line can name it without
#: importing the forensics; :data:`scara_cosim.analysis.forensics.fit_all.QUICK_T_END` is this value.
FORENSICS_QUICK_T_END = 2.0
