"""The Jacobians of a python-control system by forward differences, with the reaching law's Richardson extrapolation."""

from __future__ import annotations

import numpy as np

from scara_cosim.analysis.settings import DIFFERENCE_STEP, RICHARDSON

__all__ = ["jacobians"]


def jacobians(system, x0, u0, t: float, params, eps: float = DIFFERENCE_STEP,
              richardson: bool = RICHARDSON) -> tuple[np.ndarray, ...]:
    """(A, B, C, D) of ``control.linearize`` of ``system`` at (x0, u0, t), with the
    reaching law's Richardson extrapolation ``2 J(eps/2) - J(eps)`` when ``richardson``
    (see :func:`closed_loop_matrix`)."""
    import control

    def at(h: float) -> tuple[np.ndarray, ...]:
        lin = control.linearize(system, x0, u0, t=t, eps=h, params=params)
        return tuple(np.asarray(m, dtype=float) for m in (lin.A, lin.B, lin.C, lin.D))

    if not richardson:
        return at(eps)
    return tuple(2.0 * half - full for half, full in zip(at(eps / 2.0), at(eps)))
