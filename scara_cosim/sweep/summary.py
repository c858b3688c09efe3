"""Statistics of a sweep's table: success probability with Wilson intervals, ISE ECDFs, sensitivities."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd
from scipy import stats

from .plan import quantity_columns
from .spec import SweepSpec
from .store import grid_columns

__all__ = ["wilson_interval", "ecdf", "rank_correlation", "summarize", "COMPLETED",
           "WORST_RUNS", "ECDF_POINTS"]

#: Statuses of runs that reached t_end (their ISE covers the whole run).
COMPLETED = ("ok", "off-track")
WORST_RUNS = 5
ECDF_POINTS = 400  # at most this many points per ECDF in summary.json


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion.

    The interval is the set of p for which the score test ``|k/n - p| <= z sqrt(p(1-p)/n)``
    does not reject, which stays inside [0, 1] and is sensible at k = 0 and k = n.

    Raises
    ------
    ValueError
        If n < 1, k is outside [0, n], or confidence is outside (0, 1).
    """
    if n < 1 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n and n >= 1, got {successes}, {n}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence={confidence!r} must be in (0, 1)")
    z = float(stats.norm.ppf(0.5 + 0.5 * confidence))
    p = successes / n
    z2n = z * z / n
    centre = (p + 0.5 * z2n) / (1.0 + z2n)
    half = z * math.sqrt(p * (1.0 - p) / n + z2n / (4.0 * n)) / (1.0 + z2n)
    # The bounds are exactly 0 at k = 0 and 1 at k = n; rounding may leave them 1e-17 off.
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return lo, hi


def ecdf(values: Sequence[float], total: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Empirical CDF: sorted finite values x and P(X <= x).

    ``total`` (default: the number of values) is the sample size: with ``total`` larger
    than the finite values, the missing ones count as +inf (runs that never completed),
    so the curve levels off at the fraction that completed.
    """
    x = np.sort(np.asarray([v for v in values if v is not None and math.isfinite(v)], float))
    n = len(x) if total is None else int(total)
    if n < len(x):
        raise ValueError(f"total={total!r} is below the {len(x)} finite values")
    return x, np.arange(1, len(x) + 1) / max(n, 1)


def rank_correlation(x: Sequence[float], y: Sequence[float]) -> float | None:
    """Spearman's rank correlation (average ranks for ties); None when it is undefined
    (fewer than 3 pairs, or x or y constant)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    keep = np.isfinite(x) & np.isfinite(y)
    x, y = x[keep], y[keep]
    if len(x) < 3 or np.ptp(x) == 0.0 or np.ptp(y) == 0.0:
        return None
    rx, ry = stats.rankdata(x), stats.rankdata(y)
    return float(np.corrcoef(rx, ry)[0, 1])


def _thin(x: np.ndarray, p: np.ndarray) -> tuple[list, list]:
    if len(x) <= ECDF_POINTS:
        return x.tolist(), p.tolist()
    idx = np.unique(np.linspace(0, len(x) - 1, ECDF_POINTS).round().astype(int))
    return x[idx].tolist(), p[idx].tolist()


def _clean(value):
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return None
    if isinstance(value, (np.floating, np.integer)):
        return _clean(value.item())
    return value


def _worst(rows: pd.DataFrame, quantities: Sequence[str]) -> list[dict]:
    """Failures that stopped early first (earliest), then off-track (largest error), then
    completed runs by ISE."""
    rank = rows["status"].map({"rejected": 0, "diverged": 0, "error": 0,
                               "off-track": 1}).fillna(2)
    key = np.where(rank == 0, rows["t_fail"].fillna(0.0),
                   np.where(rank == 1, -rows["max_error"].fillna(0.0), -rows["ise"]))
    order = np.lexsort((key, rank.to_numpy()))[:WORST_RUNS]
    cols = ["run_id", "sample", *quantities, "status", "reason", "ise", "max_error", "t_fail"]
    return [{c: _clean(rows.iloc[i][c]) for c in cols} for i in order]


def _controller_summary(key: str, label: str, rows: pd.DataFrame,
                        quantities: Sequence[str]) -> dict:
    n = len(rows)
    if n == 0:
        return {"key": key, "label": label, "runs": 0, "successes": 0, "p_success": None,
                "wilson95": [None, None], "status_counts": {}, "ise": {}, "ecdf": {},
                "sensitivity": {}, "worst": []}
    ok = rows["status"] == "ok"
    completed = rows["status"].isin(COMPLETED)
    ise_done = rows.loc[completed, "ise"]
    lo, hi = wilson_interval(int(ok.sum()), n)
    x, p = ecdf(ise_done.tolist(), total=n)
    xs, ps = _thin(x, p)
    sens = {}
    for q in quantities:
        if rows[q].nunique(dropna=True) > 1:
            sens[q] = {"success": rank_correlation(rows[q], ok.astype(float)),
                       "ise": rank_correlation(rows.loc[completed, q], ise_done)}
    return {
        "key": key, "label": label, "runs": n, "successes": int(ok.sum()),
        "p_success": float(ok.sum()) / n, "wilson95": [lo, hi],
        "status_counts": {s: int(c) for s, c in rows["status"].value_counts().items()},
        "ise": {"median": _clean(ise_done.median()) if len(ise_done) else None,
                "p90": _clean(ise_done.quantile(0.9)) if len(ise_done) else None,
                "max": _clean(ise_done.max()) if len(ise_done) else None},
        "ecdf": {"ise": xs, "p": ps},
        "sensitivity": sens,
        "worst": _worst(rows, quantities),
    }


def _groups(frame: pd.DataFrame, spec: SweepSpec) -> list[dict]:
    cols = [c for c in grid_columns(spec) if c in frame]
    if not cols:
        return []
    out = []
    for key in spec.controllers:
        rows = frame[frame["controller"] == key]
        for values, part in rows.groupby(cols, dropna=False, sort=True):
            values = values if isinstance(values, tuple) else (values,)
            k, n = int((part["status"] == "ok").sum()), len(part)
            out.append({"controller": key, **{c: _clean(v) for c, v in zip(cols, values)},
                        "runs": n, "successes": k, "p_success": k / n,
                        "wilson95": list(wilson_interval(k, n)),
                        "ise_median": _clean(part.loc[part["status"].isin(COMPLETED),
                                                      "ise"].median())})
    return out


def summarize(frame: pd.DataFrame, spec: SweepSpec) -> dict:
    """``summary.json``'s content from the full table of ``spec``'s sweep.

    ISE below is ``ise_x + ise_y`` (m^2 s). Success is status "ok": the run reached t_end
    and its error norm stayed below ``max_error`` after ``after``.
    """
    frame = frame.assign(ise=frame["ise_x"] + frame["ise_y"])
    quantities = list(quantity_columns(spec))
    labels = {k: spec.controller_spec(k).label for k in spec.controllers}
    return {
        "name": spec.name, "spec_hash": spec.hash(), "runs": len(frame),
        "success": {"max_error": spec.max_error, "after": spec.after},
        "quantities": quantities,
        "controllers": [_controller_summary(k, labels.get(k, k),
                                            frame[frame["controller"] == k], quantities)
                        for k in spec.controllers],
        "groups": _groups(frame, spec),
    }
