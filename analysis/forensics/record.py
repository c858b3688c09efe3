"""The forensics.json record of a fitted hypothesis, and the choice of the best explanation per row."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from scara_cosim.study.paper import paper_row

from .choices import friction_law_of
from .fit import FitResult
from .runs import INDEXES

__all__ = ["N_TARGETS", "AS_WELL", "paper_target", "nested", "hypothesis_record", "best_of_row",
           "row_summary"]

#: Numbers each row is fitted to: ISE and ITSE, x and y.
N_TARGETS = len(INDEXES)
#: A rounded point "fits as well" when its max |rel error| is within this (absolute) of
#: the optimum's, or within 10 % of it.
AS_WELL = 0.005


def paper_target(row: str) -> tuple[float, ...]:
    """The paper's ISE_x, ISE_y, ITSE_x, ITSE_y of ``row`` (the fit's target order)."""
    paper = paper_row(row)
    return tuple(paper[k][a] for k, a in INDEXES)


def nested(values: Sequence[float]) -> dict:
    """``{"ise": {"x", "y"}, "itse": {"x", "y"}}`` from four values in :data:`INDEXES` order."""
    out: dict = {"ise": {}, "itse": {}}
    for (kind, axis), v in zip(INDEXES, values):
        out[kind][axis] = float(v) if v is not None and math.isfinite(v) else None
    return out


def _finite(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def hypothesis_record(fit: FitResult, target: Sequence[float] | None = None) -> dict:
    """One entry of ``forensics.json["hypotheses"]`` (the issue's schema plus extras).

    Extras: ``status`` and ``reason`` of the best run, ``bounds`` and ``at_bound`` of the
    free parameters, ``singular_values``, ``round_number_checks`` (1 and 2 significant
    figures), ``round_numbers_fit_as_well``, ``starts`` (each local fit), ``notes``
    (derived facts such as the SMCD surface condition), ``evaluations`` and
    ``explanation_candidate`` (fewer free parameters than targets).

    ``target`` is what was fitted (ISE_x, ISE_y, ITSE_x, ITSE_y); the paper's row by
    default.
    """
    hyp = fit.hypothesis
    if target is None:
        target = paper_target(hyp.row)
    ok = fit.indexes.ok
    rel = fit.rel_error if ok else np.full(N_TARGETS, np.nan)
    best_round = min(fit.round_checks, key=lambda c: c.max_abs_rel_error, default=None)
    err = fit.max_abs_rel_error if ok else math.inf
    record = {
        "row": hyp.row, "name": hyp.name, "description": hyp.description,
        "free": {k: float(v) for k, v in fit.values.items()},
        "fixed": dict(hyp.fixed), "n_free": hyp.n_free,
        "ours": nested(fit.indexes.values), "paper": nested(target),
        "rel_error": nested(rel), "max_abs_rel_error": _finite(err),
        "condition": _finite(fit.condition) if fit.condition is not None else None,
        "round_numbers": dict(best_round.values) if best_round else {},
        # extras
        "status": fit.indexes.status, "reason": fit.indexes.reason,
        "bounds": {p.name: [p.lower, p.upper] for p in hyp.free},
        "at_bound": [p.name for p in hyp.free
                     if math.isclose(fit.values[p.name], p.lower, rel_tol=1e-6)
                     or math.isclose(fit.values[p.name], p.upper, rel_tol=1e-6)],
        "singular_values": list(fit.singular_values),
        "rank_deficient": fit.condition is not None and not math.isfinite(fit.condition),
        "round_number_checks": [
            {"significant_figures": c.figures, "values": dict(c.values),
             "ours": nested(c.indexes.values), "max_abs_rel_error": _finite(c.max_abs_rel_error)}
            for c in fit.round_checks],
        "round_numbers_fit_as_well": (
            best_round is not None and ok
            and best_round.max_abs_rel_error <= max(err + AS_WELL, 1.1 * err)),
        "starts": [dict(s) for s in fit.starts],
        "notes": hyp.notes(fit.values) if hyp.notes else {},
        "evaluations": fit.evaluations,
        "explanation_candidate": hyp.n_free < N_TARGETS,
        "plant_friction_law": friction_law_of(dict(hyp.config(fit.values).plant)),
    }
    return record


def _near(records: Sequence[Mapping]) -> list[Mapping]:
    cands = [r for r in records if r["explanation_candidate"]
             and r["max_abs_rel_error"] is not None]
    if not cands:
        return []
    e = min(r["max_abs_rel_error"] for r in cands)
    return [r for r in cands if r["max_abs_rel_error"] <= max(2.0 * e, e + 0.01)]


def best_of_row(records: Sequence[Mapping], friction: str | None = None) -> Mapping | None:
    """The explanation of a row: fewest free parameters among the nearly best fits.

    Only hypotheses with fewer free parameters than targets compete. With ``e`` the
    smallest max |rel error| among them, the nearly best are those within
    ``max(2 e, e + 0.01)``; of these the one with the fewest free parameters wins, then
    one whose plant has the friction law ``friction`` (the one plant that ran every row:
    see :func:`~scara_cosim.analysis.forensics.consistency.consistent_friction`), then the smaller
    error. None when no candidate has indexes.
    """
    near = _near(records)
    return min(near, key=lambda r: (r["n_free"], _other_law(r, friction),
                                    r["max_abs_rel_error"])) if near else None


def _other_law(record: Mapping, friction: str | None) -> bool:
    return friction is not None and record.get("plant_friction_law") != friction


def row_summary(records: Sequence[Mapping], friction: str | None = None) -> dict:
    """Per row: the best hypothesis by the rule of :func:`best_of_row` (``friction`` as
    there), those as good (as near the best error, with as few free parameters), and the
    ranking."""
    rows: dict[str, dict] = {}
    for row in dict.fromkeys(r["row"] for r in records):
        mine = [r for r in records if r["row"] == row]
        best = best_of_row(mine, friction)
        ranked = sorted(mine, key=lambda r: (r["max_abs_rel_error"] is None,
                                             r["max_abs_rel_error"] or 0.0))
        as_good = [r["name"] for r in _near(mine)
                   if best and r is not best and r["n_free"] == best["n_free"]]
        rows[row] = {
            "best": best["name"] if best else None,
            "as_good": as_good,
            "best_max_abs_rel_error": best["max_abs_rel_error"] if best else None,
            "best_n_free": best["n_free"] if best else None,
            "ranking": [{"name": r["name"], "n_free": r["n_free"],
                         "max_abs_rel_error": r["max_abs_rel_error"]} for r in ranked],
        }
    return rows
