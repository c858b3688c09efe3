"""The reproduction report: our results beside the paper's, as report.md and report.html."""

from __future__ import annotations

import os
import urllib.parse
from collections.abc import Mapping
from pathlib import Path

from scara_cosim.analysis.forensics import forensics_blocks
from scara_cosim.analysis import analysis_blocks
from scara_cosim.analysis.sampled.section import sampled_blocks
from scara_cosim.tune import tune_blocks
from scara_cosim.control import is_import_path
from scara_cosim.sim.result_file import write_atomic, write_json
from scara_cosim.report import (Animation, Figure, Heading, Table, Text, sweep_blocks, to_html,
                                to_markdown)
from scara_cosim.study import PAPER_LABELS, PAPER_TABLE1
from scara_cosim.study.experiments import QUICK_SCALE

from scara_cosim.app.report_page.differences import differences_section
from scara_cosim.app.report_page.formatting import fp_text, metric, num, percent_difference
from scara_cosim.app.report_page.data import collect_report_data
from scara_cosim.app.reproduction.results import StudyResults

__all__ = ["TITLE", "GENERATED_MARK", "build_report", "docs_base", "docs_page", "write_report"]

TITLE = "scara-cosim: reproduction of the PD / PD+G / ID / SMCD comparison on the SR-800 FMU"


def _figure(data: Mapping, folder: Path, key: str, caption: str) -> list:
    name = data["figures"].get(key)
    return [Figure(folder / name, caption)] if name is not None else []


def _mode(data: Mapping) -> str:
    """What the runs' lengths were, from the runs themselves."""
    one = next(iter(data["table1"].values()))
    two = next(iter(data["experiment2"].values()))
    if data["quick"]:
        return (f"**Quick mode**: every run is {round(1 / QUICK_SCALE)} times shorter "
                f"({one['t_end']:g} s; {two['t_end']:g} s with the perturbation at "
                f"{two['t_perturb']:g} s), so the numbers are not comparable with the "
                "paper's; this mode checks the pipeline.")
    return (f"Full runs: experiment 1 lasts {one['t_end']:g} s, experiment 2 "
            f"{two['t_end']:g} s with FP from {two['t_perturb']:g} s.")


def _forensics_time(data: Mapping) -> tuple[str, float]:
    """Words on the forensics' share of the wall time, and that share in s."""
    f = data.get("forensics")
    if not f:
        return "", 0.0
    return f" (of which {f['wall_time']:.1f} s for the forensics' {f['runs']} runs)", f["wall_time"]


def _intro(data: Mapping) -> list:
    exp1 = next(iter(data["table1"].values()))
    wall, steps = data["wall_time"], data["steps"]
    words, forensic = _forensics_time(data)
    return [
        Heading(TITLE, 1),
        Text(f"Written by `scara-cosim reproduce` on {data['date']} "
             f"(commit {data['commit']}). {_mode(data)} Every number here was computed by "
             "this run; numbers labelled *paper* are the paper's (Table 1 and section 4.2)."),
        Text(f"Setup (docs/experiments.md): the FMU `ScaraSR800.fmu` stepped by fmpy at dt = "
             f"{exp1['dt'] * 1e3:g} ms with zero-order hold; the arm starts at rest at q = (0, 0); "
             "ISE and ITSE by the trapezoidal rule on the communication points. The run took "
             f"{wall:.1f} s{words} for {steps:,} co-simulation steps"
             f"{' of the study' if words else ''} "
             f"({steps / max(wall - forensic, 1e-9):,.0f} steps/s)."),
        *_own_controllers(data),
    ]


def _own_controllers(data: Mapping) -> list:
    """Where the controllers given by import path come from (none in the default study)."""
    own = [s for s in data["specs"] if is_import_path(s["controller"])]
    if not own:
        return []
    return [Text("Controllers of your own, given by import path (no paper values; in "
                 "experiment 2 at the SMCD's FP): "
                 + "; ".join(f"{s['label']} = `{s['controller']}`" for s in own) + ".")]


def _table1_rows(data: Mapping) -> tuple:
    rows = []
    for spec in data["specs"]:
        res = data["table1"].get(spec["key"])
        paper = PAPER_TABLE1.get(spec["controller"]) if spec["paper"] else None
        for index in ("ise", "itse"):
            ok = res is None or res["status"] == "ok"
            cells = [spec["label"] + ("" if ok else f" ({res['status']})"), index.upper()]
            for i, axis in enumerate(("x", "y")):
                ours = metric(res, index, axis)
                theirs = paper[index][i] if paper else None
                cells += [num(ours), num(theirs)]
                if not data["quick"]:  # tenfold shorter runs: a difference would mislead
                    cells.append(percent_difference(ours, theirs))
            rows.append(tuple(cells))
    return tuple(rows)


def _table1_table(data: Mapping) -> Table:
    """Table 1 beside the paper's, with the differences only when the runs are as long."""
    if data["quick"]:
        return Table(("controller", "index", "X ours", "X paper", "Y ours", "Y paper"),
                     _table1_rows(data),
                     "Table 1 beside the paper's: ours from the quick mode's shorter runs, so "
                     "no difference is given. Rows marked \"not the paper's\" are our "
                     "variants; the paper has no values for them.")
    return Table(("controller", "index", "X ours", "X paper", "X diff", "Y ours", "Y paper",
                  "Y diff"), _table1_rows(data),
                 "Table 1 side by side: ours, the paper's and (ours - paper) / paper. Rows "
                 "marked \"not the paper's\" are our variants; the paper has no values for "
                 "them.")


def _table1(data: Mapping, folder: Path) -> list:
    t1 = data["table1"]
    ranked = sorted((s for s in data["specs"] if metric(t1.get(s["key"]), "ise", "x")),
                    key=lambda s: metric(t1[s["key"]], "ise", "x")
                    + metric(t1[s["key"]], "ise", "y"))
    paper_rank = sorted(PAPER_TABLE1, key=lambda k: sum(PAPER_TABLE1[k]["ise"]))
    return [
        Heading("Table 1: tracking without perturbation (experiment 1)"),
        _table1_table(data),
        Text("Ranking by ISE_x + ISE_y, best first. Ours: "
             + ", ".join(s["label"] for s in ranked) + ". The paper's: "
             + ", ".join(PAPER_LABELS.get(k, k) for k in paper_rank) + "."),
        *_couplings(data["specs"], t1),
        *_figure(data, folder, "fig3", "Figure 3 (ours): end-effector paths and the reference "
                 "flower, experiment 1"),
        *_figure(data, folder, "fig4", "Figure 4 (ours): x and y position errors, experiment 1"),
        *_animation(data, folder),
    ]


def _animation(data: Mapping, folder: Path) -> list:
    """Experiment 1's arms moving (outputs.py wrote the page; the HTML embeds its player)."""
    name = data["figures"].get("animation")
    return [Animation(folder / name, "Experiment 1 played back: the arm of each of the "
                      "paper's laws on the flower, its path so far and its joint torques "
                      "(also on its own in `" + name + "`; `scara-cosim animate` makes more, "
                      "docs/cli.md)")] if name else []


def _couplings(specs, runs: Mapping) -> list:
    """A line for each run whose torques did not act at once (docs/controller-fmus.md)."""
    late = [(s["label"], runs[s["key"]]["coupling"]) for s in specs
            if runs.get(s["key"], {}).get("coupling", "direct") != "direct"]
    if not late:
        return []
    return [Text("Coupling: the torque each controller computes at t_k acts on the plant from "
                 "t_k, except " + "; ".join(f"{label}: {how}" for label, how in late)
                 + " (a controller FMU without direct feedthrough: its torques follow its "
                 "inputs a step later).")]


def _experiment2(data: Mapping, folder: Path) -> list:
    rows = []
    for spec in data["specs"]:
        res = data["experiment2"].get(spec["key"])
        if res is None:
            continue
        rows.append((spec["label"], f"{res['fp']:g}", res["status"], num(res["t_fail"]),
                     num(res["max_error_after"]), num(metric(res, "ise", "x")),
                     num(metric(res, "ise", "y"))))
    runs = data["experiment2"]
    t_p = next(iter(runs.values()))["t_perturb"] if runs else 0.0
    return [
        Heading("Experiment 2: the paper's FP values on the plant"),
        Text(f"FP acts on the plant's M12, M21, M22 from t = {t_p:g} s; the controllers keep "
             "the nominal model. Each controller runs at the FP the paper says it tolerates "
             "(the variants at the SMCD's)."),
        Table(("controller", "FP", "status", "t_fail (s)", "max error after the perturbation (m)",
               "ISE x", "ISE y"), tuple(rows)),
        *_figure(data, folder, "fig5", "Figure 5 (ours): paths under the perturbation"),
        *_figure(data, folder, "fig6", "Figure 6 (ours): position errors under the perturbation "
                 "(dotted line: the perturbation time)"),
    ]


def _linear_text(row: Mapping | None) -> str:
    if row is None:
        return "-"
    if row.get("linear_stable_to_ceiling"):
        return "stable to the ceiling"
    return f"{row['linear_limit']:.2f}"


def _robustness(data: Mapping, folder: Path) -> list:
    linear = {row["controller"]: row for row in data["analysis"].get("fp_table", [])}
    rows = []
    for spec in data["specs"]:
        s = data["searches"].get(spec["key"])
        if s is None:
            continue
        rows.append((spec["label"], fp_text(s["fp_tolerated"]), num(s["fp_failed"]),
                     num(s["paper_fp"]), _linear_text(linear.get(spec["key"])),
                     f"{s['trajectory_ceiling']:.2f}", f"{s['global_ceiling']:.2f}"))
    any_search = next(iter(data["searches"].values()), None)
    text = ("No FP search was run." if any_search is None else
            f"Tolerated (our criterion, docs/experiments.md): the run completes, the state stays "
            f"finite, M stays positive definite (the FMU discards a step otherwise), and after "
            f"the perturbation the tracking error norm stays below "
            f"{any_search['tolerated_error']:g} m. A coarse scan of [1, ceiling along the "
            f"controller's own trajectory] then bisection to a bracket of {any_search['tol']:g} "
            "in FP; the FMU state is snapshotted at the perturbation time so each candidate "
            "simulates only the second half.")
    notes = [Text(f"{spec['label']}: {data['searches'][spec['key']]['note']}.")
             for spec in data["specs"] if data["searches"].get(spec["key"], {}).get("note")]
    failed = data.get("failed_searches", {})  # stored runs from before it was recorded
    notes += [Text(f"{spec['label']}: its FP search did not end ({failed[spec['key']]}); the "
                   "table has no row for it.") for spec in data["specs"] if spec["key"] in failed]
    return [
        Heading("Robustness: the largest tolerated FP"),
        Text(text),
        *notes,
        Table(("controller", "largest tolerated FP (ours)", "first failing FP", "paper",
               "linearised loop stable up to", "M positive definite along its trajectory up to",
               "M positive definite for every q2 up to"), tuple(rows)),
        *_figure(data, folder, "fp_search", "Largest tolerated FP: ours and the paper's"),
        *_figure(data, folder, "analysis_max_real_vs_fp", "Largest real part of the "
                 "frozen-time poles against FP (linearised loops)"),
    ]


def _uncertainty(data: Mapping, folder: Path) -> list:
    u = data.get("uncertainty")
    if not u:
        return []
    figures = {k: folder / name for k, name in u["figures"].items()}
    variant = "; here its small `[quick]` variant" if u["spec"].get("quick") else ""
    return [
        Heading("Beyond the paper: when more than FP is unknown"),
        Text("The paper's robustness study moves one number, FP. This section runs the "
             f"shipped sweep `scara_cosim/studies/uncertainty.toml` (docs/sweep.md{variant}): "
             f"{u['summary']['runs']} runs in {u['wall_time']:.1f} s, each plant drawn at random "
             "and shared by every controller, the controllers keeping the nominal model. "
             "The table of every run is `uncertainty/runs/` (Parquet), its statistics "
             "`uncertainty/summary.json`."),
        *sweep_blocks(u["summary"], u["spec"], figures, level=3),
    ]


def _analysis(data: Mapping, folder: Path) -> list:
    if not data["analysis"]:
        return []
    labels = {s["key"]: s["label"] for s in data["specs"]}
    return analysis_blocks(data["analysis"], labels) + [
        *_figure(data, folder, "analysis_pole_map", "Frozen-time closed-loop poles along the "
                 "flower"),
        *_figure(data, folder, "analysis_pole_migration", "Pole migration as FP grows "
                 "(controllers nominal)"),
    ]


def _sampled(data: Mapping, folder: Path) -> list:
    sampled = data["analysis"].get("sampled") if data["analysis"] else None
    if not sampled:
        return []
    labels = {s["key"]: s["label"] for s in data["specs"]}
    return sampled_blocks(sampled, labels, data["analysis"]["nominal"]) + [
        *_figure(data, folder, "analysis_sampled_radius_vs_dt", "The sampled loops' largest "
                 "|z| over the flower against the sample time, and the equivalent continuous "
                 "rate"),
        *_figure(data, folder, "analysis_margins_vs_fp", "Worst margins over the flower "
                 "against the plant's FP (controllers nominal; past a loop's FP limit they "
                 "describe an unstable loop)"),
        *_figure(data, folder, "analysis_joint_loop", "Joint 1's loop broken at its torque, "
                 "at each controller's point of smallest disk margin: Bode and Nyquist"),
    ]


def _tuned(data: Mapping) -> list:
    """The fair comparison of ``reproduce --tuned DIR``, from DIR/tune.json."""
    tuned = data.get("tuned")
    if not tuned:
        return []
    pareto = Path(tuned["folder"]) / "pareto.png"
    return tune_blocks(tuned, pareto if pareto.exists() else None, level=2,
                       title=f"Fair comparison: {tuned['name']} (`{tuned['folder']}`)")


def _forensics(data: Mapping, folder: Path) -> list:
    if not data.get("forensics"):
        return []
    name = data["figures"].get("forensics_residuals")
    return forensics_blocks(data["forensics"], folder / name if name else None)


def _files(data: Mapping) -> list:
    """The files beside the report, each a link relative to it (a copy away from them,
    docs/results.md, shows their names: to_markdown with figures=False)."""
    names = sorted(set(data["files"]) | {"report.md", "report.html"})
    return [Heading("Files"), Text("Written next to this report: " + ", ".join(
        f"[`{n}`]({urllib.parse.quote(n)})" for n in names) + ".")]


def docs_base(out: Path) -> str | None:
    """The project's docs/ folder relative to the report folder ``out``, as a link base.

    The report's ``docs/NAME.md`` references link there, so they open from the report's
    folder on the machine that ran it (and from a folder moved within the checkout). None
    when the package does not run from a checkout with its docs (a wheel): plain text then.
    """
    docs = Path(__file__).resolve().parents[3] / "docs"
    if not (docs / "architecture.md").is_file():
        return None
    relative = Path(os.path.relpath(docs, Path(out).resolve())).as_posix()
    return urllib.parse.quote(relative) + "/"


def build_report(data: Mapping, folder: Path | None = None) -> list:
    """The report's blocks from :func:`~.report_data.collect_report_data`'s data.

    ``folder`` holds the figures (the reproduction's output folder); the figures are
    named there, and embedded only by :func:`~scara_cosim.report.document.to_html`.
    """
    folder = Path(".") if folder is None else Path(folder)
    return (_intro(data) + _table1(data, folder) + _experiment2(data, folder)
            + _robustness(data, folder) + _uncertainty(data, folder)
            + _analysis(data, folder) + _sampled(data, folder) + _tuned(data)
            + _forensics(data, folder) + differences_section(data) + _files(data))


GENERATED_MARK = "<!-- generated by `scara-cosim reproduce --docs`; do not edit by hand -->"


def docs_page(data: Mapping) -> str:
    """The docs copy of the report (docs/results.md): its text and tables, no figures."""
    return GENERATED_MARK + "\n\n" + to_markdown(build_report(data), figures=False)


def write_report(rep: StudyResults, docs: Path | None = None) -> dict[str, Path]:
    """Write ``report.md`` and the self-contained ``report.html``; returns their paths.

    ``docs``, when given, also gets the report's text and tables without the figures
    (the project's docs/results.md), and the data they were rendered from beside it
    (``docs`` with the suffix ``.json``), from which the page can be regenerated.
    """
    data = collect_report_data(rep)
    blocks = build_report(data, rep.out)
    md = rep.out / "report.md"
    page = rep.out / "report.html"
    base = docs_base(rep.out)
    md.write_text(to_markdown(blocks, docs=base), encoding="utf-8")
    page.write_text(to_html(blocks, TITLE, docs=base), encoding="utf-8")
    files = {"report_md": md, "report_html": page}
    if docs is not None:
        docs = Path(docs)
        text = docs_page(data)  # written as the JSON beside it: whole, its folder made
        write_atomic(docs, lambda f: f.write(text))
        stored = write_json(docs.with_suffix(".json"), data)
        files.update(docs=docs, docs_data=stored)
    return files
