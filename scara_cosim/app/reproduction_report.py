"""The reproduction report: our results beside the paper's, as report.md and report.html."""

from __future__ import annotations

import datetime
import subprocess
from collections.abc import Mapping
from pathlib import Path

from analysis.pipeline import analysis_blocks
from scara_cosim.report.document import Figure, Heading, Table, Text, to_html, to_markdown
from scara_cosim.report.sweep import sweep_blocks
from scara_cosim.study.paper import PAPER_LABELS, PAPER_TABLE1

from .differences import differences_section
from .formatting import fp_text, max_error_after, metric, num, percent_difference
from .reproduction import Reproduction

__all__ = ["TITLE", "GENERATED_MARK", "build_report", "write_report"]

TITLE = "scara-cosim: reproduction of the PD / PD+G / ID / SMCD comparison on the SR-800 FMU"


def _commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, timeout=5, cwd=Path(__file__).parent)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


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
                ours = metric(res, index, axis)
                theirs = paper[index][i] if paper else None
                cells += [num(ours), num(theirs), percent_difference(ours, theirs)]
            rows.append(tuple(cells))
    ranked = sorted((s for s in rep.specs if metric(rep.table1.get(s.key), "ise", "x")),
                    key=lambda s: metric(rep.table1[s.key], "ise", "x")
                    + metric(rep.table1[s.key], "ise", "y"))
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
        rows.append((spec.label, f"{res.fp:g}", res.status, num(res.t_fail),
                     num(max_error_after(res)), num(metric(res, "ise", "x")),
                     num(metric(res, "ise", "y"))))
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
        rows.append((spec.label, fp_text(s.fp_tolerated), num(s.fp_failed), num(s.paper_fp),
                     _linear_text(linear.get(spec.key)), f"{s.trajectory_ceiling:.2f}",
                     f"{s.global_ceiling:.2f}"))
    crit = any_search.criterion if any_search else None
    text = ("No FP search was run." if crit is None else
            f"Tolerated (our criterion, docs/experiments.md): the run completes, the state stays "
            f"finite, M stays positive definite (the FMU discards a step otherwise), and after "
            f"the perturbation the tracking error norm stays below {crit.tolerated_error:g} m. "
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


def _uncertainty(rep: Reproduction) -> list:
    u = rep.uncertainty
    if u is None:
        return []
    figures = {k: rep.files[f"uncertainty_{k}"] for k in ("success", "ecdf")
               if f"uncertainty_{k}" in rep.files}
    variant = "; here its small `[quick]` variant" if u.spec.get("quick") else ""
    return [
        Heading("Beyond the paper: when more than FP is unknown"),
        Text("The paper's robustness study moves one number, FP. This section runs the "
             f"shipped sweep `studies/uncertainty.toml` (docs/sweep.md{variant}): "
             f"{u.summary['runs']} runs in {u.wall_time:.1f} s, each plant drawn at random "
             "and shared by every controller, the controllers keeping the nominal model. "
             "The table of every run is `uncertainty/runs/` (Parquet), its statistics "
             "`uncertainty/summary.json`."),
        *sweep_blocks(u.summary, u.spec, figures, level=3),
    ]


def _analysis(rep: Reproduction) -> list:
    if not rep.analysis:
        return []
    return analysis_blocks(rep.analysis, rep.labels) + [
        *_figure(rep, "analysis_pole_map", "Frozen-time closed-loop poles along the flower"),
        *_figure(rep, "analysis_pole_migration", "Pole migration as FP grows (controllers "
                 "nominal)"),
    ]


def _files(rep: Reproduction) -> list:
    names = sorted({Path(p).name for p in rep.files.values()} | {"report.md", "report.html"})
    return [Heading("Files"), Text("Written next to this report: " + ", ".join(
        f"`{n}`" for n in names) + ".")]


def build_report(rep: Reproduction) -> list:
    """The report's blocks, from one reproduction's results."""
    return (_intro(rep) + _table1(rep) + _experiment2(rep) + _robustness(rep)
            + _uncertainty(rep) + _analysis(rep) + differences_section(rep) + _files(rep))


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
