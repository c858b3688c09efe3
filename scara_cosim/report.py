"""The reproduction report: our results beside the paper's, as report.md and report.html."""

from __future__ import annotations

import datetime
import math
import subprocess
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .document import Bullets, Figure, Heading, Table, Text, to_html, to_markdown
from .master import RunResult
from .paper import PAPER_LABELS, PAPER_TABLE1
from .reproduce import Reproduction

__all__ = ["percent_difference", "build_report", "write_report"]

TITLE = "scara-cosim: reproduction of the PD / PD+G / ID / SMCD comparison on the SR-800 FMU"


def percent_difference(ours: float | None, paper: float | None) -> str:
    """``(ours - paper) / paper`` as "+12.3 %", or "-" when either is missing."""
    if ours is None or paper is None or paper == 0.0:
        return "-"
    return f"{100.0 * (ours - paper) / paper:+.1f} %"


def _num(v: float | None, digits: int = 4) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}g}"


def _fp(v: float | None) -> str:
    return "none (fails at FP = 1)" if v is None else _num(v)


def _commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, timeout=5, cwd=Path(__file__).parent)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _metric(res: RunResult | None, index: str, axis: str) -> float | None:
    if res is None or res.metrics is None:
        return None
    return getattr(res.metrics, f"{index}_{axis}")


def _max_error_after(res: RunResult) -> float | None:
    after = res.log.t >= res.t_perturb
    if not after.any():
        return None
    return float(np.hypot(res.log.ex[after], res.log.ey[after]).max())


def _figure(rep: Reproduction, key: str, caption: str) -> list:
    path = rep.files.get(key)
    return [Figure(Path(path), caption)] if path is not None and Path(path).exists() else []


def _intro(rep: Reproduction) -> list:
    exp1 = next(iter(rep.table1.values()))
    mode = ("**Quick mode**: every run is ten times shorter (13 s; 26 s with the "
            "perturbation at 13 s), so the numbers are not comparable with the paper's; "
            "this mode checks the pipeline." if rep.quick else
            "Full runs: experiment 1 lasts 130 s, experiment 2 260 s with FP from 130 s.")
    return [
        Heading(TITLE, 1),
        Text(f"Written by `scara-cosim reproduce` on {datetime.date.today().isoformat()} "
             f"(commit {_commit()}). {mode} Every number here was computed by this run; "
             "numbers labelled *paper* are the paper's (Table 1 and section 4.2)."),
        Text(f"Setup (docs/experiments.md): the FMU `ScaraSR800.fmu` stepped by fmpy at dt = "
             f"{exp1.dt * 1e3:g} ms with zero-order hold; the arm starts at rest at q = (0, 0); "
             "ISE and ITSE by the trapezoidal rule on the communication points. The run took "
             f"{rep.wall_time:.1f} s for {rep.steps:,} co-simulation steps "
             f"({rep.steps / max(rep.wall_time, 1e-9):,.0f} steps/s)."),
    ]


def _table1(rep: Reproduction) -> list:
    rows = []
    for spec in rep.specs:
        res = rep.table1.get(spec.key)
        paper = PAPER_TABLE1.get(spec.controller) if spec.paper else None
        for index in ("ise", "itse"):
            cells = [spec.label + ("" if res is None or res.ok else f" ({res.status})"),
                     index.upper()]
            for i, axis in enumerate(("x", "y")):
                ours = _metric(res, index, axis)
                theirs = paper[index][i] if paper else None
                cells += [_num(ours), _num(theirs), percent_difference(ours, theirs)]
            rows.append(tuple(cells))
    ranked = sorted((s for s in rep.specs if _metric(rep.table1.get(s.key), "ise", "x")),
                    key=lambda s: _metric(rep.table1[s.key], "ise", "x")
                    + _metric(rep.table1[s.key], "ise", "y"))
    paper_rank = sorted(PAPER_TABLE1, key=lambda k: sum(PAPER_TABLE1[k]["ise"]))
    labels = dict(PAPER_LABELS)
    return [
        Heading("Table 1: tracking without perturbation (experiment 1)"),
        Table(("controller", "index", "X ours", "X paper", "X diff", "Y ours", "Y paper",
               "Y diff"), tuple(rows),
              "Table 1 side by side: ours, the paper's and (ours - paper) / paper. Rows "
              "marked \"not the paper's\" are our variants; the paper has no values for them."),
        Text("Ranking by ISE_x + ISE_y, best first. Ours: "
             + ", ".join(s.label for s in ranked) + ". The paper's: "
             + ", ".join(labels.get(k, k) for k in paper_rank) + "."),
        *_figure(rep, "fig3", "Figure 3 (ours): end-effector paths and the reference flower, "
                 "experiment 1"),
        *_figure(rep, "fig4", "Figure 4 (ours): x and y position errors, experiment 1"),
    ]


def _experiment2(rep: Reproduction) -> list:
    rows = []
    for spec in rep.specs:
        res = rep.experiment2.get(spec.key)
        if res is None:
            continue
        rows.append((spec.label, f"{res.fp:g}", res.status, _num(res.t_fail),
                     _num(_max_error_after(res)), _num(_metric(res, "ise", "x")),
                     _num(_metric(res, "ise", "y"))))
    t_p = next(iter(rep.experiment2.values())).t_perturb if rep.experiment2 else 0.0
    return [
        Heading("Experiment 2: the paper's FP values on the plant"),
        Text(f"FP acts on the plant's M12, M21, M22 from t = {t_p:g} s; the controllers keep "
             "the nominal model. Each controller runs at the FP the paper says it tolerates "
             "(the variants at the SMCD's)."),
        Table(("controller", "FP", "status", "t_fail (s)", "max error after the perturbation (m)",
               "ISE x", "ISE y"), tuple(rows)),
        *_figure(rep, "fig5", "Figure 5 (ours): paths under the perturbation"),
        *_figure(rep, "fig6", "Figure 6 (ours): position errors under the perturbation "
                 "(dotted line: the perturbation time)"),
    ]


def _linear_rows(rep: Reproduction) -> dict[str, dict]:
    return {row["controller"]: row for row in rep.analysis.get("fp_table", [])}


def _linear_text(row: Mapping | None) -> str:
    if row is None:
        return "-"
    if row.get("linear_stable_to_ceiling"):
        return "stable to the ceiling"
    return f"{row['linear_limit']:.2f}"


def _robustness(rep: Reproduction) -> list:
    linear = _linear_rows(rep)
    rows = []
    any_search = next(iter(rep.searches.values()), None)
    for spec in rep.specs:
        s = rep.searches.get(spec.key)
        if s is None:
            continue
        rows.append((spec.label, _fp(s.fp_tolerated), _num(s.fp_failed), _num(s.paper_fp),
                     _linear_text(linear.get(spec.key)), f"{s.trajectory_ceiling:.2f}",
                     f"{s.global_ceiling:.2f}"))
    crit = any_search.criterion if any_search else None
    text = ("No FP search was run." if crit is None else
            f"Tolerated (our criterion, docs/experiments.md): the run completes, the state stays "
            f"finite, M stays positive definite (the FMU discards a step otherwise), and after "
            f"the perturbation the tracking error norm stays below {crit.error_bound:g} m. "
            f"A coarse scan of [1, ceiling along the controller's own trajectory] then "
            f"bisection to a bracket of {any_search.tol:g} in FP; the FMU state is "
            "snapshotted at the perturbation time so each candidate simulates only the "
            "second half.")
    return [
        Heading("Robustness: the largest tolerated FP"),
        Text(text),
        Table(("controller", "largest tolerated FP (ours)", "first failing FP", "paper",
               "linearised loop stable up to", "M positive definite along its trajectory up to",
               "M positive definite for every q2 up to"), tuple(rows)),
        *_figure(rep, "fp_search", "Largest tolerated FP: ours and the paper's"),
        *_figure(rep, "analysis_max_real_vs_fp", "Largest real part of the frozen-time poles "
                 "against FP (linearised loops)"),
    ]


def _analysis(rep: Reproduction) -> list:
    from analysis.report import analysis_blocks  # analysis builds on this package

    if not rep.analysis:
        return []
    return analysis_blocks(rep.analysis, rep.labels) + [
        *_figure(rep, "analysis_pole_map", "Frozen-time closed-loop poles along the flower"),
        *_figure(rep, "analysis_pole_migration", "Pole migration as FP grows (controllers "
                 "nominal)"),
    ]


def _ratio(a: float | None, b: float | None) -> str:
    return "-" if a is None or b is None or b == 0 else f"{a / b:.3g}"


def _change(a: float | None, b: float | None) -> str:
    """Relative change of a from b, to 3 significant digits however small."""
    return "-" if a is None or b is None or b == 0 else f"{100.0 * (a - b) / b:+.3g} %"


def _indexes_against_paper(res: RunResult | None, controller: str) -> str:
    """"ISE x 0.0585 (-0.1 %), ..." for the four indexes against the paper's row."""
    paper = PAPER_TABLE1[controller]
    parts = []
    for index in ("ise", "itse"):
        for i, axis in enumerate(("x", "y")):
            ours = _metric(res, index, axis)
            parts.append(f"{index.upper()}_{axis} {_num(ours)} "
                         f"({percent_difference(ours, paper[index][i])})")
    return ", ".join(parts)


def _worst_factor(res: RunResult | None, controller: str) -> float | None:
    """The largest factor (>= 1) between one of our four indexes and the paper's."""
    paper = PAPER_TABLE1[controller]
    factors = []
    for index in ("ise", "itse"):
        for i, axis in enumerate(("x", "y")):
            ours = _metric(res, index, axis)
            if ours is None or not ours > 0.0:
                return None
            ratio = ours / paper[index][i]
            factors.append(max(ratio, 1.0 / ratio))
    return max(factors)


def _friction_entry(probe, res: RunResult, base: RunResult | None) -> str:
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
            f"{probe.what} gives {_indexes_against_paper(res, 'pdg')}: {verdict}.")


def _differences(rep: Reproduction) -> list:
    from analysis.report import format_roots

    t1, items = rep.table1, []
    surf = rep.analysis.get("surface", {}).get("paper") if rep.analysis else None
    if surf is not None and "smcd" in t1:
        smcd_x = _metric(t1["smcd"], "ise", "x")
        text = (f"**The SMCD surface condition.** The paper's own gains give lp^2 = "
                f"{surf['lp'] ** 2:.4g} against 4 ld li = {4 * surf['ld'] * surf['li']:.4g}: "
                f"the condition fails, the surface roots are {format_roots(surf['roots'])} "
                f"(zeta = {surf['zeta']:.3g}), and the error rings. Our SMCD ISE_x is "
                f"{_num(smcd_x)}, {_ratio(smcd_x, PAPER_TABLE1['smcd']['ise'][0])} times the "
                "paper's (Table 1, Figure 3).")
        if "smcd-designed" in t1:
            d = t1["smcd-designed"]
            printed_f, designed_f = _worst_factor(t1["smcd"], "smcd"), _worst_factor(d, "smcd")
            closer = (printed_f is not None and designed_f is not None
                      and designed_f * 10.0 < printed_f)
            text += (" With a surface that meets the condition (row \"SMCD, surface with "
                     f"zeta = 1.2\"): {_indexes_against_paper(d, 'smcd')}. Every index is "
                     f"then within a factor {_num(designed_f, 3)} of the paper's, against "
                     f"{_num(printed_f, 3)} with the printed gains"
                     + (": the paper's SMCD row fits a surface that meets its condition far "
                        "better than the printed gains." if closer else "."))
        items.append(text)
    if "id" in t1:
        far = _worst_factor(t1["id"], "id")
        items.append(f"**The missing inverse-dynamics gains.** The paper gives none; we use "
                     f"the PD gains (Kp = 40, Kv = 10): {_indexes_against_paper(t1['id'], 'id')}"
                     + (", so the paper's ID ran with other gains." if far and far > 1.5
                        else "."))
    for key, (probe, res) in rep.probe_results.items():
        if key == "pdg-smooth-friction":
            items.append(_friction_entry(probe, res, t1.get(probe.baseline)))
            continue
        base = t1.get(probe.baseline)
        bx, px = _metric(base, "ise", "x"), _metric(res, "ise", "x")
        by, py = _metric(base, "ise", "y"), _metric(res, "ise", "y")
        if key == "pd-c21-skew":
            head = "**The C21 coefficient.** Kept as printed (0.3418)."
        else:
            head = "**The unstated initial pose.** We start stretched along x (docs/experiments.md)."
        items.append(f"{head} A PD run with the {probe.what} gives ISE = ({_num(px, 6)}, "
                     f"{_num(py, 6)}) against ({_num(bx, 6)}, {_num(by, 6)}): "
                     f"{_change(px, bx)} and {_change(py, by)}.")
    if rep.searches:
        parts = [f"{s.label}: {_fp(rep.searches[s.key].fp_tolerated)} (paper "
                 f"{_num(rep.searches[s.key].paper_fp)})" for s in rep.specs
                 if s.paper and s.key in rep.searches]
        ceiling = next(iter(rep.searches.values())).global_ceiling
        e2 = [f"{s.label} at FP {rep.experiment2[s.key].fp:g}: "
              f"{rep.experiment2[s.key].status}, max error "
              f"{_num(_max_error_after(rep.experiment2[s.key]), 3)} m"
              for s in rep.specs if s.paper and s.key in rep.experiment2]
        items.append("**The tolerance criterion.** The paper does not say what \"tolerated\" "
                     "means. Under our stated criterion the largest tolerated FP is "
                     + "; ".join(parts) + ". At the paper's own values: " + "; ".join(e2)
                     + f". For every q2, M is positive definite only below FP = {ceiling:.2f}.")
    if "smcd-task" in t1:
        r = t1["smcd-task"]
        items.append("**Joint or task space.** The paper says its SMCD acts on the "
                     "end-effector error, but eq. 14 is written in joint space; we run the "
                     f"joint form as the SMCD and the task-space form as a variant: ISE = "
                     f"({_num(_metric(r, 'ise', 'x'))}, {_num(_metric(r, 'ise', 'y'))}), "
                     f"status {r.status}.")
    return [Heading("Where we differ from the paper, and why"),
            Text("One entry per difference, each with the number from this run that shows "
                 "it. The equations, misprints and our fixes are in docs/model.md."),
            Bullets(tuple(items))]


def _files(rep: Reproduction) -> list:
    names = sorted({Path(p).name for p in rep.files.values()} | {"report.md", "report.html"})
    return [Heading("Files"), Text("Written next to this report: " + ", ".join(
        f"`{n}`" for n in names) + ".")]


def build_report(rep: Reproduction) -> list:
    """The report's blocks, from one reproduction's results."""
    return (_intro(rep) + _table1(rep) + _experiment2(rep) + _robustness(rep)
            + _analysis(rep) + _differences(rep) + _files(rep))


GENERATED_MARK = "<!-- generated by `scara-cosim reproduce --docs`; do not edit by hand -->"


def write_report(rep: Reproduction, docs: Path | None = None) -> dict[str, Path]:
    """Write ``report.md`` and the self-contained ``report.html``; returns their paths.

    ``docs``, when given, also gets the report's text and tables without the figures
    (the project's docs/results.md).
    """
    blocks = build_report(rep)
    md = rep.out / "report.md"
    page = rep.out / "report.html"
    md.write_text(to_markdown(blocks), encoding="utf-8")
    page.write_text(to_html(blocks, TITLE), encoding="utf-8")
    files = {"report_md": md, "report_html": page}
    if docs is not None:
        Path(docs).write_text(GENERATED_MARK + "\n\n" + to_markdown(blocks, figures=False),
                              encoding="utf-8")
        files["docs"] = Path(docs)
    return files
