"""The analysis's fixed settings: the full and quick run sizes, the finite-difference step, the quick forensics' run length."""

from __future__ import annotations

from types import MappingProxyType

__all__ = ["ANALYSIS_SIZES", "DIFFERENCE_STEP", "RICHARDSON", "FORENSICS_QUICK_T_END"]

#: Linearisation points, FP grid values and bisection tolerance in FP of the full (False)
#: and the quick (True) analysis.
ANALYSIS_SIZES = MappingProxyType({
    False: MappingProxyType({"n_points": 48, "n_fp": 16, "tol": 0.1}),
    True: MappingProxyType({"n_points": 24, "n_fp": 6, "tol": 0.5}),
})

#: Forward-difference step of ``control.linearize``.
DIFFERENCE_STEP = 1e-7

#: Whether the Jacobian combines the steps h and h/2 as ``2 A(h/2) - A(h)``: the reaching
#: law's curvature jumps at s = 0, where every linearisation point sits, so a plain forward
#: difference is off by ``li h / beta`` relative; the extrapolation removes that error.
RICHARDSON = True

#: Run length of ``forensics --quick`` (experiment 2's scan: FP from this time, twice as
#: long): enough to run every hypothesis and fit, far too short to compare with the paper.
#: Kept here, beside the other sizes, so that the command line can name it without
#: importing the forensics; :data:`analysis.forensics.pipeline.QUICK_T_END` is this value.
FORENSICS_QUICK_T_END = 2.0
