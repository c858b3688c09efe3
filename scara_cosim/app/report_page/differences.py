"""The report's "where we differ from the paper" entries, one function per difference."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from types import MappingProxyType

from scara_cosim.analysis.numbers import format_roots
from scara_cosim.control import PAPER_PD_GAINS
from scara_cosim.model import nominal_parameters
from scara_cosim.report import Bullets, Heading, Text
from scara_cosim.study import PAPER_TABLE1
from scara_cosim.study.probe_runs import Difference
from scara_cosim.study.specs import short_label

from scara_cosim.app.report_page.forensic_differences import (c21_clause, forensic_clause, loop_entry, space_clause,
                                   start_pose_clause, surface_clause, threshold_clause)
from scara_cosim.app.report_page.formatting import fp_text, metric, num, percent_difference

__all__ = ["difference_items", "differences_section", "probe_entry"]

Run = Mapping  # one run of the report data (see report_data)


def _gain_text(pair) -> str:
    """A diagonal gain as one number when both axes share it, else as the pair."""
    return f"{pair[0]:g}" if pair[0] == pair[1] else f"({pair[0]:g}, {pair[1]:g})"


def _ratio(a: float | None, b: float | None) -> str:
    return "-" if a is None or b is None or b == 0 else f"{a / b:.3g}"


def _change(a: float | None, b: float | None) -> str:
    """Relative change of a from b, to 3 significant digits however small."""
    return "-" if a is None or b is None or b == 0 else f"{100.0 * (a - b) / b:+.3g} %"


def _indexes_against_paper(res: Run | None, controller: str) -> str:
    """"ISE x 0.0585 (-0.1 %), ..." for the four indexes against the paper's row."""
    paper = PAPER_TABLE1[controller]
    parts = []
    for index in ("ise", "itse"):
        for i, axis in enumerate(("x", "y")):
            ours = metric(res, index, axis)
            parts.append(f"{index.upper()}_{axis} {num(ours)} "
                         f"({percent_difference(ours, paper[index][i])})")
    return ", ".join(parts)


def _worst_factor(res: Run | None, controller: str) -> float | None:
    """The largest factor (>= 1) between one of our four indexes and the paper's."""
    paper = PAPER_TABLE1[controller]
    factors = []
    for index in ("ise", "itse"):
        for i, axis in enumerate(("x", "y")):
            ours = metric(res, index, axis)
            if ours is None or not ours > 0.0:
                return None
            ratio = ours / paper[index][i]
            factors.append(max(ratio, 1.0 / ratio))
    return max(factors)


def _spec(data: Mapping, key: str) -> Mapping:
    return next(s for s in data["specs"] if s["key"] == key)


def _designed_surface(data: Mapping) -> str:
    t1 = data["table1"]
    d = t1["smcd-designed"]
    printed_f, designed_f = _worst_factor(t1["smcd"], "smcd"), _worst_factor(d, "smcd")
    closer = printed_f is not None and designed_f is not None and designed_f * 10.0 < printed_f
    row = short_label(_spec(data, "smcd-designed")["label"])
    return (f" With a surface that meets the condition (row \"{row}\"): "
            f"{_indexes_against_paper(d, 'smcd')}. Every index is "
            f"then within a factor {num(designed_f, 3)} of the paper's, against "
            f"{num(printed_f, 3)} with the printed gains"
            + (": the paper's SMCD row fits a surface that meets its condition far "
               "better than the printed gains." if closer else "."))


def _surface_condition(data: Mapping) -> str | None:
    t1 = data["table1"]
    surf = data["analysis"].get("surface", {}).get("paper") if data["analysis"] else None
    if surf is None or "smcd" not in t1:
        return None
    smcd_x = metric(t1["smcd"], "ise", "x")
    text = (f"**The SMCD surface condition.** The paper's own gains give lp^2 = "
            f"{surf['lp'] ** 2:.4g} against 4 ld li = {4 * surf['ld'] * surf['li']:.4g}: "
            f"the condition fails, the surface roots are {format_roots(surf['roots'])} "
            f"(zeta = {surf['zeta']:.3g}), and the error rings. Our SMCD ISE_x is "
            f"{num(smcd_x)}, {_ratio(smcd_x, PAPER_TABLE1['smcd']['ise'][0])} times the "
            "paper's (Table 1, Figure 3).")
    return text + _designed_surface(data) if "smcd-designed" in t1 else text


def _inverse_dynamics_gains(data: Mapping) -> str | None:
    if "id" not in data["table1"]:
        return None
    res = data["table1"]["id"]
    far = _worst_factor(res, "id")
    gains = _spec(data, "id")["gains"]
    pd_gains = {k: list(v) for k, v in PAPER_PD_GAINS.items()}
    which = "the PD gains" if gains == pd_gains else "the gains"
    return (f"**The missing inverse-dynamics gains.** The paper gives none; we use {which} "
            f"(Kp = {_gain_text(gains['kp'])}, Kv = {_gain_text(gains['kv'])}): "
            f"{_indexes_against_paper(res, 'id')}"
            + (", so the paper's ID ran with other gains." if far and far > 1.5 else "."))


def _plant_change(head: str, probe: Mapping, base: Run | None) -> str:
    res = probe["run"]
    bx, px = metric(base, "ise", "x"), metric(res, "ise", "x")
    by, py = metric(base, "ise", "y"), metric(res, "ise", "y")
    return (f"{head} A PD run with the {probe['what']} gives ISE = ({num(px, 6)}, "
            f"{num(py, 6)}) against ({num(bx, 6)}, {num(by, 6)}): "
            f"{_change(px, bx)} and {_change(py, by)}.")


def _c21_coefficient(probe: Mapping, base: Run | None) -> str:
    printed = nominal_parameters().C21_s2
    return _plant_change(f"**The C21 coefficient.** Kept as printed ({printed:g}).", probe,
                         base)


def _initial_pose(probe: Mapping, base: Run | None) -> str:
    return _plant_change("**The unstated initial pose.** We start stretched along x "
                         "(docs/experiments.md).", probe, base)


def _friction_law(probe: Mapping, base: Run | None) -> str:
    res = probe["run"]
    sign_f, smooth_f = _worst_factor(base, "pdg"), _worst_factor(res, "pdg")
    if smooth_f is not None and sign_f is not None and smooth_f < 1.01 < sign_f:
        verdict = (f"every index within {100 * (smooth_f - 1):.2g} % of the paper's: its PD+G "
                   "row fits a smooth friction, which the compensation cancels")
    else:
        verdict = "smooth friction does not explain the difference in this run"
    return ("**Friction: sign() with stiction, or the paper's sig().** The paper calls f "
            "viscous and writes it `sig(qd)`; we use Coulomb friction fc sign(qd) with exact "
            "stiction (docs/model.md), where PD+G's compensation, sampled at the communication "
            "points, cannot cancel the plant's friction near rest. Against the paper's PD+G "
            f"row that gives {_indexes_against_paper(base, 'pdg')}. A PD+G run with "
            f"{probe['what']} gives {_indexes_against_paper(res, 'pdg')}: {verdict}.")


ProbeEntry = Callable[[Mapping, Mapping | None], str]

#: The entry each kind of probe backs, chosen by the probe's difference.
_PROBE_ENTRIES: MappingProxyType[Difference, ProbeEntry] = MappingProxyType({
    Difference.C21_COEFFICIENT: _c21_coefficient,
    Difference.INITIAL_POSE: _initial_pose,
    Difference.FRICTION_LAW: _friction_law,
})


#: What the forensics adds to the entry of each kind of probe.
_PROBE_CLAUSES: MappingProxyType[Difference, Callable[[Mapping], str]] = MappingProxyType({
    Difference.C21_COEFFICIENT: c21_clause,
    Difference.INITIAL_POSE: start_pose_clause,
    Difference.FRICTION_LAW: lambda f: forensic_clause(f, "pdg"),
})


def probe_entry(probe: Mapping, base: Run | None) -> str:
    """The entry a probe run backs, against its experiment-1 baseline ``base``.

    ``probe`` is one probe of the report data: ``key``, ``what``, ``difference`` (the
    name of a :class:`~scara_cosim.study.specs.Difference`) and its ``run``.

    Raises
    ------
    KeyError
        If no entry is written for the probe's difference.
    """
    try:
        entry = _PROBE_ENTRIES[Difference[probe["difference"]]]
    except KeyError:
        raise KeyError(f"probe {probe['key']!r}: no report entry for "
                       f"{probe['difference']!r}") from None
    return entry(probe, base)


def _tolerance_criterion(data: Mapping) -> str | None:
    searches, e2 = data["searches"], data["experiment2"]
    if not searches:
        return None
    paper = [s for s in data["specs"] if s["paper"]]
    parts = [f"{s['label']}: {fp_text(searches[s['key']]['fp_tolerated'])} (paper "
             f"{num(searches[s['key']]['paper_fp'])})" for s in paper if s["key"] in searches]
    ceiling = next(iter(searches.values()))["global_ceiling"]
    at_paper = [f"{s['label']} at FP {e2[s['key']]['fp']:g}: {e2[s['key']]['status']}, max "
                f"error {num(e2[s['key']]['max_error_after'], 3)} m"
                for s in paper if s["key"] in e2]
    return ("**The tolerance criterion.** The paper does not say what \"tolerated\" "
            "means. Under our stated criterion the largest tolerated FP is "
            + "; ".join(parts) + ". At the paper's own values: " + "; ".join(at_paper)
            + f". For every q2, M is positive definite only below FP = {ceiling:.2f}.")


def _joint_or_task_space(data: Mapping) -> str | None:
    if "smcd-task" not in data["table1"]:
        return None
    r = data["table1"]["smcd-task"]
    return ("**Joint or task space.** The paper says its SMCD acts on the "
            "end-effector error, but eq. 14 is written in joint space; we run the "
            f"joint form as the SMCD and the task-space form as a variant: ISE = "
            f"({num(metric(r, 'ise', 'x'))}, {num(metric(r, 'ise', 'y'))}), "
            f"status {r['status']}.")


def _with(entry: str | None, clause: str) -> str | None:
    return None if entry is None else entry + clause


def difference_items(data: Mapping) -> tuple[str, ...]:
    """Every entry the report data has the runs for, in the report's order.

    With forensics in the data, each entry ends with what the fitted hypotheses say
    about it, and one entry on sampled against continuous control is added.
    """
    f = data.get("forensics") or {}
    items = [_with(_surface_condition(data), surface_clause(f)),
             _with(_inverse_dynamics_gains(data), forensic_clause(f, "id"))]
    items += [probe_entry(probe, data["table1"].get(probe["baseline"]))
              + _PROBE_CLAUSES[Difference[probe["difference"]]](f)
              for probe in data["probes"]]
    items += [_with(_tolerance_criterion(data), threshold_clause(f)),
              _with(_joint_or_task_space(data), space_clause(f)), loop_entry(f)]
    return tuple(item for item in items if item is not None)


def differences_section(data: Mapping) -> list:
    """The "where we differ from the paper, and why" section as document blocks."""
    return [Heading("Where we differ from the paper, and why"),
            Text("One entry per difference, each with the number from this run that shows "
                 "it. The equations, misprints and our fixes are in docs/model.md."),
            Bullets(difference_items(data))]
