"""The report section "Reading the paper's numbers", as document blocks built from forensics.json."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from scara_cosim.report import Figure, Heading, Table, Text
from scara_cosim.study import PAPER_CONTROLLERS, PAPER_LABELS
from scara_cosim.study.paper import PAPER_FP_TOLERATED

from .record import N_TARGETS
from .verdict import (format_values, friction_sentence, row_sentence, start_pose_sentence,
                      threshold_sentence)

__all__ = ["TOP", "forensics_blocks"]

#: Hypotheses shown per row (the printed one is always shown as well).
TOP = 6
_CELLS = (("ise", "x"), ("ise", "y"), ("itse", "x"), ("itse", "y"))


def _cell(h: Mapping, kind: str, axis: str) -> str:
    ours, rel = h["ours"][kind][axis], h["rel_error"][kind][axis]
    return "—" if ours is None else f"{ours:.4g} ({rel:+.1%})"


def _hyp_row(h: Mapping, best: str | None) -> tuple[str, ...]:
    name = f"**{h['name']}**" if h["name"] == best else h["name"]
    cond = "—" if h["condition"] is None else f"{h['condition']:.3g}"
    if h["n_free"] and h["condition"] is None:
        cond = "singular"
    rounds = "—" if not h["n_free"] else ("yes" if h["round_numbers_fit_as_well"] else "no")
    err = "—" if h["max_abs_rel_error"] is None else f"{h['max_abs_rel_error']:.2%}"
    return (name, str(h["n_free"]), format_values(h["free"]) or "—",
            *(_cell(h, k, a) for k, a in _CELLS), err, cond, rounds)


def _row_blocks(row: str, data: Mapping) -> list:
    mine = [h for h in data["hypotheses"] if h["row"] == row]
    best = data["rows"][row]["best"]
    shown = sorted((h for h in mine if h["max_abs_rel_error"] is not None),
                   key=lambda h: h["max_abs_rel_error"])[:TOP]
    printed = next((h for h in mine if h["name"].endswith("-as-printed")), None)
    if printed and printed not in shown:
        shown.append(printed)
    paper = mine[0]["paper"]
    header = ("hypothesis", "free", "values", "ISE x", "ISE y", "ITSE x", "ITSE y",
              "max abs error", "condition", "round numbers as good")
    rows = [("paper", "", "", *(f"{paper[k][a]:.4g}" for k, a in _CELLS), "", "", "")]
    rows += [_hyp_row(h, best) for h in shown]
    return [Heading(PAPER_LABELS.get(row, row), 3), Text(row_sentence(row, data)),
            Table(header, tuple(rows), caption=f"{PAPER_LABELS.get(row, row)}: the best "
                  f"{len(shown)} of {len(mine)} hypotheses (ours and (ours - paper) / paper); "
                  "the chosen explanation in bold.")]


def _threshold_blocks(scan: Mapping | None) -> list:
    out = [Heading("The tolerated FP (experiment 2)", 3)]
    if not scan:
        return out + [Text(threshold_sentence(scan))]
    part = scan["best"]
    rows = [r for r in PAPER_CONTROLLERS if r in part["scans"]]
    header = ("criterion", *(f"{PAPER_LABELS.get(r, r)} (paper {PAPER_FP_TOLERATED[r]:g})"
                             for r in rows), "one bound for all")

    def interval(v) -> str:
        lo, hi = v  # None: infinite (a failed run below the paper's value makes lo so)
        if lo is None or (hi is not None and lo >= hi):
            return "none"
        return f"({lo:.3g}, {'inf' if hi is None else f'{hi:.3g}'}] m"

    table = tuple((c["words"].replace(" b ", " b "),
                   *(interval(c["rows"][r]["0.5"]) for r in rows),
                   "yes" if c["common"]["0.5"] else "no") for c in part["criteria"])
    return out + [
        Text(threshold_sentence(scan, "best") + " " + threshold_sentence(scan, "as_printed")),
        Table(header, table, caption="Bounds b on the tracking-error norm under which each "
              "row's largest tolerated FP comes out within 0.5 of the paper's (each row run "
              "with its best explanation)."),
    ]


def forensics_blocks(data: Mapping, figure: Path | None = None) -> list:
    """The section's blocks: method, one part per row, the FP criteria, the figure."""
    n = len(data["hypotheses"])
    out = [
        Heading("Reading the paper's numbers"),
        Text(f"{n} named hypotheses about what the authors ran, each a set of modelling "
             "choices with a few free parameters, fitted to the paper's four indexes of its "
             "row by least squares on log(ours / paper) (bounded, several starts; "
             f"{data['runs']} runs of {data['setting']['t_end']:g} s). Four numbers cannot "
             "prove a hypothesis: each one shows its number of free parameters, the condition "
             "number of the fit's Jacobian (large: the data cannot pin the values down) and "
             "whether the values rounded to one or two significant figures fit as well. The "
             "explanation of a row is the hypothesis with the fewest free parameters among "
             "those within twice the best error (or 1 % of it), and of those one on the "
             "plant whose friction law fits every informative row; a fit with "
             f"{N_TARGETS} free parameters, as many as numbers, is shown but never chosen."),
    ]
    for row in (r for r in PAPER_CONTROLLERS if r in data["rows"]):
        out += _row_blocks(row, data)
    shared = [t for t in (friction_sentence(data), start_pose_sentence(data)) if t]
    if shared:
        out += [Heading("One plant, one start", 3), Text(" ".join(shared))]
    out += _threshold_blocks(data.get("thresholds"))
    if figure is not None:
        out.append(Figure(Path(figure), "Residuals log10(ours / paper) of each row's best "
                          "hypotheses (the chosen explanation in bold)"))
    return out
