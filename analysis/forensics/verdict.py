"""Plain sentences of what the authors most likely ran, written from a forensics result (no numbers typed in)."""

from __future__ import annotations

import math
from collections.abc import Mapping

from scara_cosim.study import PAPER_LABELS
from scara_cosim.study.paper import PAPER_FP_TOLERATED

from .consistency import INFORMATIVE, consistent_friction

__all__ = ["EXPLAINED", "CLOSE", "row_sentence", "threshold_sentence", "format_values",
           "friction_sentence", "start_pose_sentence"]

#: Max |rel error| up to which a hypothesis is said to explain a row.
EXPLAINED = 0.05
#: Up to this it is the best explanation found, beyond it nothing tried explains the row
#: (the same bound makes a row informative about the plant's friction).
CLOSE = INFORMATIVE


def format_values(values: Mapping[str, float]) -> str:
    """``"kp = 12.3, kv = 4.56"`` with four significant figures."""
    return ", ".join(f"{k} = {v:.4g}" for k, v in values.items())


def _what(record: Mapping) -> str:
    text = record["description"].rstrip(".")
    return text[0].lower() + text[1:] if text else record["name"]


def _free_part(record: Mapping) -> str:
    if not record["n_free"]:
        return "no free parameter"
    part = f"{record['n_free']} free ({format_values(record['free'])}"
    if record.get("round_numbers_fit_as_well"):
        part += f"; the round {format_values(record['round_numbers'])} fits as well"
    return part + ")"


def row_sentence(row: str, data: Mapping) -> str:
    """One sentence for ``row`` from ``data`` (the forensics.json content).

    The row's best hypothesis is ``data["rows"][row]["best"]``; its error decides the
    wording: explained (within :data:`EXPLAINED`), best found (within :data:`CLOSE`), or
    unexplained.
    """
    label = PAPER_LABELS.get(row, row)
    summary = data["rows"].get(row)
    if not summary or summary["best"] is None:
        return f"{label}: no hypothesis produced indexes."
    rec = next(h for h in data["hypotheses"] if h["name"] == summary["best"])
    err = rec["max_abs_rel_error"]
    others = summary.get("as_good") or []
    tail = f" As good: {', '.join(others)}." if others else ""
    notes = rec.get("notes") or {}
    if "condition_met" in notes:
        tail = (f" Its surface {'meets' if notes['condition_met'] else 'does not meet'} the "
                f"paper's condition lp^2 > 4 ld li ({notes['lp2']:.4g} against "
                f"{notes['four_ld_li']:.4g}).") + tail
    if err <= EXPLAINED:
        return (f"{label}: the authors most likely ran {_what(rec)} — {_free_part(rec)}, "
                f"every index within {err:.1%} of the paper's.{tail}")
    if err <= CLOSE:
        return (f"{label}: the best explanation found is {_what(rec)} — {_free_part(rec)}, "
                f"with indexes up to {err:.1%} from the paper's; the rest is unexplained.{tail}")
    return (f"{label}: no hypothesis tried explains the paper's row; the closest, "
            f"{_what(rec)} ({_free_part(rec)}), is up to {err:.0%} off.")


def threshold_sentence(scan: Mapping | None, which: str = "best") -> str:
    """One sentence on hypothesis 6 from ``data["thresholds"]`` (None when not scanned)."""
    if not scan or which not in scan:
        return "The tolerance criteria were not scanned."
    part = scan[which]
    rows = list(part["scans"])
    values = ", ".join(f"{PAPER_FP_TOLERATED[r]:g}" for r in rows)
    names = ", ".join(PAPER_LABELS.get(r, r) for r in rows)
    what = "their best explanations" if which == "best" else "the printed laws"
    if part["explained_by"]:
        return (f"With {what} ({names}), the criteria {', '.join(part['explained_by'])} each "
                f"have one bound under which the paper's {values} all come out (to within 0.5).")
    loose = part["explained_within_5_percent_by"]
    tail = (f"; within 5 % only {', '.join(loose)} can" if loose
            else "; not even within 5 % of each value")
    return (f"With {what} ({names}), no single criterion scanned (error bounds over a "
            f"window, or a settling rule) gives the paper's {values} together{tail}.")


def friction_sentence(data: Mapping) -> str | None:
    """Which friction law fits every informative row, from ``data["consistency"]`` (see
    :func:`~scara_cosim.analysis.forensics.consistency.consistent_friction`)."""
    found = consistent_friction((data.get("consistency") or {}).get("friction"))
    if found is None:
        return None
    law, worst = found["law"], found["worst"]
    names = " and ".join(PAPER_LABELS[r] for r in found["rows"])
    rest = "; ".join(f"{k}: {v:.1%}" for k, v in worst.items() if k != law and math.isfinite(v))
    return (f"One plant ran every row. Of the friction laws, {law} is the one that fits "
            f"{names} together (worst of them {worst[law]:.1%}; the others: {rest}); among "
            f"equally good explanations of a row, one on this plant is chosen.")


def start_pose_sentence(data: Mapping) -> str | None:
    """Whether the start pose that fits PD best fits the other rows' explanations too."""
    check = (data.get("consistency") or {}).get("start_pose")
    if not check or not check["rows"]:
        return None
    q0 = ", ".join(f"{v:.3g}" for v in check["q0"])
    parts = [f"{PAPER_LABELS[r]} {v['from_zero']:.1%} -> "
             + ("failed" if v["at_q0"] is None else f"{v['at_q0']:.1%}")
             for r, v in check["rows"].items()]
    worse = [r for r, v in check["rows"].items()
             if v["at_q0"] is None or v["at_q0"] > v["from_zero"]]
    verdict = ("so the rows do not share it: the start at q = (0, 0) stands" if worse
               else "so it fits them all")
    return (f"From the start pose that fits PD best, q0 = ({q0}) rad, the other rows' "
            f"explanations go (max |rel error|) {'; '.join(parts)}: {verdict}.")
