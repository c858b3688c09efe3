"""What the forensics adds to each "where we differ" entry: sentences computed from forensics.json."""

from __future__ import annotations

from collections.abc import Mapping

from scara_cosim.analysis.forensics import row_sentence, threshold_sentence
from scara_cosim.analysis.forensics.verdict import format_values
from scara_cosim.study import PAPER_CONTROLLERS, PAPER_LABELS

__all__ = ["forensic_clause", "surface_clause", "start_pose_clause", "c21_clause",
           "threshold_clause", "loop_entry", "space_clause"]


def _record(data: Mapping, name: str) -> Mapping | None:
    return next((h for h in data.get("hypotheses", ()) if h["name"] == name), None)


def _err(rec: Mapping | None) -> str:
    if rec is None or rec["max_abs_rel_error"] is None:
        return "no indexes"
    return f"{rec['max_abs_rel_error']:.1%}"


def forensic_clause(data: Mapping, row: str) -> str:
    """" Forensics: <the row's sentence>" when the row was fitted, else ""."""
    if not data or row not in data.get("rows", {}):
        return ""
    return " Forensics: " + row_sentence(row, data)


def surface_clause(data: Mapping) -> str:
    """The SMCD row's forensics sentence, which says whether its best explanation meets
    the paper's surface condition (when its surface is known)."""
    return forensic_clause(data, "smcd")


def start_pose_clause(data: Mapping) -> str:
    """The start pose that fits the PD row best, against the as-printed start."""
    fit, printed = _record(data or {}, "pd-start-pose"), _record(data or {}, "pd-as-printed")
    if fit is None or printed is None:
        return ""
    return (f" Forensics: a free start pose fits the PD row best at "
            f"{format_values(fit['free'])} rad ({fit['n_free']} free, max |rel error| "
            f"{_err(fit)} against {_err(printed)} from q = (0, 0); rounded: "
            + ("fits as well" if fit["round_numbers_fit_as_well"] else "fits worse") + ").")


def _against_printed(data: Mapping, variant: str, words: str) -> list[str]:
    """Per row holding both runs, ``words`` filled with the row's label and the max |rel
    error| of its as-printed and its ``<row>-<variant>`` hypotheses."""
    parts = []
    for row in PAPER_CONTROLLERS:
        a, b = _record(data or {}, f"{row}-as-printed"), _record(data or {}, f"{row}-{variant}")
        if a and b:
            parts.append(words.format(label=PAPER_LABELS[row], printed=_err(a), variant=_err(b)))
    return parts


def c21_clause(data: Mapping) -> str:
    """Per row: max |rel error| with C21 as printed and at its skew-symmetric value."""
    parts = _against_printed(data, "c21-skew", "{label} {printed} -> {variant}")
    if not parts:
        return ""
    return (" Forensics, max |rel error| against the paper with C21 as printed -> "
            "skew-symmetric in plant and model: " + "; ".join(parts) + ".")


def threshold_clause(data: Mapping) -> str:
    """Hypothesis 6, in one or two sentences."""
    if not data or not data.get("thresholds"):
        return ""
    return (" Forensics: " + threshold_sentence(data["thresholds"], "as_printed") + " "
            + threshold_sentence(data["thresholds"], "best"))


def loop_entry(data: Mapping) -> str | None:
    """The entry on sampled against continuous control, or None without the runs."""
    parts = _against_printed(data, "continuous", "{label} {printed} sampled, {variant} continuous")
    if not parts:
        return None
    return ("**Sampled or continuous control.** We hold each torque over the 1 ms step; the "
            "paper ran MATLAB, most likely with the controller inside the ODE. With the "
            "controller evaluated at every solver stage on the model-exchange FMU (friction "
            "switches located by the solver), the max |rel error| against the paper's row is: "
            + "; ".join(parts) + ".")


def space_clause(data: Mapping) -> str:
    """Joint against task space, each with lp, li and ld free."""
    joint = _record(data or {}, "smcd-free-lp-li-ld")
    task = _record(data or {}, "smcd-task-free-lp-li-ld")
    if joint is None or task is None:
        return ""
    return (f" Forensics, with lp, li and ld free (3 values): the joint-space SMCD fits the "
            f"paper's row to {_err(joint)}, the task-space one to {_err(task)}.")
