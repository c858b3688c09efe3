"""How the reproduction report writes numbers: significant digits, missing values, differences."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from scara_cosim.sim import RunResult

__all__ = ["percent_difference", "num", "fp_text", "metric", "max_error_after"]


def percent_difference(ours: float | None, paper: float | None) -> str:
    """``(ours - paper) / paper`` as "+12.3 %", or "-" when either is missing."""
    if ours is None or paper is None or paper == 0.0:
        return "-"
    return f"{100.0 * (ours - paper) / paper:+.1f} %"


def num(v: float | None, digits: int = 4) -> str:
    """``v`` to ``digits`` significant digits; "-" for a missing value or NaN."""
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}g}"


def fp_text(v: float | None) -> str:
    """A largest tolerated FP, or the words for a search that tolerated none."""
    return "none (fails at FP = 1)" if v is None else num(v)


def metric(run: Mapping | None, index: str, axis: str) -> float | None:
    """``run[index][axis]`` of a run's report data (e.g. "ise", "x"); None without one."""
    if run is None:
        return None
    return run[index][axis]


def max_error_after(res: RunResult) -> float | None:
    """Largest tracking-error norm logged from the perturbation time on; None if none."""
    after = res.log.t >= res.t_perturb
    if not after.any():
        return None
    return float(np.hypot(res.log.ex[after], res.log.ey[after]).max())
