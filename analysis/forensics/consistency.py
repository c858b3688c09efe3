"""Cross-row checks: one plant and one start pose ran every row, so a choice must fit them all."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from scara_cosim.study import PAPER_CONTROLLERS

from .choices import FRICTIONS
from .fit import Evaluator, FitResult, log_residuals
from .record import best_of_row, paper_target

__all__ = ["friction_table", "consistent_friction", "start_pose_check", "START_POSE_FIT",
           "INFORMATIVE"]

#: The hypothesis whose fitted start pose the other rows are run from.
START_POSE_FIT = "pd-start-pose"
#: A row informs the choice of the friction law when one law brings its printed run
#: within this max |rel error|; rows no law brings near (their printed gains are far
#: off) say nothing about the plant.
INFORMATIVE = 0.25


def _err(rec: Mapping | None) -> float | None:
    return None if rec is None else rec["max_abs_rel_error"]


def friction_table(records: Sequence[Mapping]) -> dict:
    """Per friction law of the plant, each row's max |rel error| with the printed values.

    ``sign`` is the as-printed run; the other laws are the rows' ``<row>-friction-<law>``
    hypotheses (in the law's model too, for the rows that compensate friction). Returns
    ``{law: {"rows": {row: error}, "worst": the largest}}``; a law fits every row only
    if its worst is small.
    """
    by_name = {r["name"]: r for r in records}
    rows = [r for r in PAPER_CONTROLLERS if any(h["row"] == r for h in records)]
    out = {}
    for law in FRICTIONS:
        suffix = "as-printed" if law == "sign" else f"friction-{law}"
        errs = {row: _err(by_name.get(f"{row}-{suffix}")) for row in rows}
        known = [e for e in errs.values() if e is not None]
        out[law] = {"rows": errs, "worst": max(known) if known else None}
    return out


def consistent_friction(table: Mapping | None) -> dict | None:
    """The friction law that fits every informative row of :func:`friction_table` best.

    Returns ``{"law", "rows" (the informative rows), "worst" (per law, the largest max
    |rel error| over those rows)}``, or None when no row is informative.
    """
    if not table:
        return None
    rows = [r for r in PAPER_CONTROLLERS if any(
        (t["rows"].get(r) or math.inf) <= INFORMATIVE for t in table.values())]
    if not rows:
        return None
    worst = {law: max((t["rows"].get(r) or math.inf) for r in rows) for law, t in table.items()}
    return {"law": min(worst, key=worst.get), "rows": rows, "worst": worst}


def start_pose_check(fits: Sequence[FitResult], records: Sequence[Mapping],
                     evaluator: Evaluator, friction: str | None = None) -> dict | None:
    """Each other row's explanation run again from the start pose that fits PD best.

    The free values stay those fitted from q = (0, 0); ``friction`` is passed to
    :func:`~scara_cosim.analysis.forensics.record.best_of_row`. Returns ``{"q0": [...], "rows":
    {row: {"hypothesis", "at_q0", "from_zero"}}}`` (max |rel errors|), or None when the
    PD start-pose fit is not among ``fits``.
    """
    pose = next((f for f in fits if f.hypothesis.name == START_POSE_FIT), None)
    if pose is None or not pose.indexes.ok:
        return None
    q0 = (pose.values["q01"], pose.values["q02"])
    runs = []
    for row in PAPER_CONTROLLERS:
        best = (best_of_row([r for r in records if r["row"] == row], friction)
                if row != "pd" else None)
        fit = next((f for f in fits if best and f.hypothesis.name == best["name"]), None)
        if fit is not None:
            runs.append((row, fit, fit.hypothesis.config(fit.values).replace(q0=q0)))
    results = evaluator([c for _, _, c in runs])
    out = {}
    for (row, fit, _), res in zip(runs, results):
        rel = np.expm1(log_residuals(res, paper_target(row)))
        out[row] = {"hypothesis": fit.hypothesis.name, "from_zero": fit.max_abs_rel_error,
                    "at_q0": float(np.max(np.abs(rel))) if res.ok else None}
    return {"q0": list(q0), "rows": out}
