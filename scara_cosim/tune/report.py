"""The tuning report: the paper's gains against the tuned ones per controller, the Pareto figure, the commands that rerun the best."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from ..report import Figure, Heading, Table, Text, to_html
from .rerun import rerun_line

__all__ = ["GAINS_FROM", "plot_pareto", "tune_blocks", "write_tune_report"]

#: tune.json's ``gains_from`` of the untuned gains, as the report's table says it.
GAINS_FROM = {"paper": "paper", "ours": "ours (the paper prints none)",
              "defaults": "the law's defaults"}


def plot_pareto(data: Mapping, path: Path) -> Path:
    """Tracking (the objective) against robustness of every feasible trial, the front
    joined, the paper's gains marked, one colour per controller."""
    from ..report import new_figure, save_figure
    from ..report.legends import legend_beside

    fig = new_figure(figsize=(7.0, 4.6), layout="constrained")
    ax = fig.subplots()
    for i, (key, found) in enumerate(data["controllers"].items()):
        trials = [t for t in found["trials"] if t["feasible"] and t["value"] is not None
                  and t["robustness"] is not None]
        ax.scatter([t["value"] for t in trials], [t["robustness"] for t in trials], s=12,
                   color=f"C{i}", alpha=0.5, label=f"{key}: trials")
        front = sorted((t for t in trials if t["number"] in found["pareto"]),
                       key=lambda t: t["value"])
        ax.plot([t["value"] for t in front], [t["robustness"] for t in front], "-o", ms=4,
                color=f"C{i}", label=f"{key}: Pareto front")
        paper = found.get("paper")
        if paper and paper["value"] is not None and paper["robustness"] is not None:
            ax.plot([paper["value"]], [paper["robustness"]], "*", ms=14, color=f"C{i}",
                    markeredgecolor="k",
                    label=f"{key}: untuned, {GAINS_FROM[paper.get('gains_from', 'paper')]}")
    ax.set_xscale("log")
    ax.set_xlabel(f"objective ({data['objective']}, experiment 1)")
    ax.set_ylabel("error after the perturbation / tolerated error (experiment 2)")
    ax.grid(True, which="both", alpha=0.3)
    legend_beside(ax, fontsize=7)  # the front runs into the frame's corners
    save_figure(fig, path)
    return path


def _number(value) -> str:
    return "—" if value is None else f"{value:.4g}"


def _gain(value, digits: str = ".4g", pair: str = "({}, {})") -> str:
    """A gain as one number, or a value per joint in ``pair``'s form (``--gain`` takes
    ``"{},{}"``)."""
    if isinstance(value, (int, float)):
        return format(value, digits)
    return pair.format(*(format(v, digits) for v in value))


def _row(key: str, which: str, entry: Mapping | None, fp: float | None) -> tuple:
    if entry is None:
        return (key, which, "none feasible", "—", "—", "—", "—", "—", "—")
    gains = ", ".join(f"{n} = {_gain(v)}" for n, v in entry["gains"].items()) or "its own"
    found = entry.get("indexes", entry)
    return (key, which, gains, _number(found.get("ise")), _number(found.get("itse")),
            _number(entry.get("robustness")), _number(entry.get("success")), _number(fp),
            "yes" if entry.get("feasible", True) else "no")


def _rerun(key: str, best: Mapping) -> str:
    """The command that reruns ``best``; a tune.json older than its ``rerun`` field gets
    the experiment that does (the study key is no ``run --controller`` name)."""
    if "rerun" in best:
        return rerun_line(best["rerun"])
    return rerun_line(["experiment", "1", "--controllers", key, "--out", f"rerun-{key}",
                       *(w for n, v in best["gains"].items()
                         for w in ("--gain", f"{key}:{n}={_gain(v, '', '{},{}')}"))])


def _limits(tau) -> str:
    if tau is None:
        return "No torque limits."
    return (f"Every run's torques clipped to ±{tau[0]:g} N.m (joint 1) and ±{tau[1]:g} N.m "
            "(joint 2).")


def tune_blocks(data: Mapping, pareto: Path | None, level: int = 1,
                title: str | None = None) -> list:
    """The report's blocks from tune.json's content (tune's report.html, and the
    reproduction report's "fair comparison" section at ``level`` 2)."""
    rows = []
    for key, found in data["controllers"].items():
        paper, best = found.get("paper"), found["best"]
        rows.append(_row(key, GAINS_FROM[(paper or {}).get("gains_from", "paper")], paper,
                         (paper or {}).get("fp_tolerated")))
        rows.append(_row(key, "tuned", None if best is None else
                         next(t for t in found["trials"] if t["number"] == best["number"]),
                         (best or {}).get("fp_tolerated")))
    lines = [_rerun(key, found["best"]) for key, found in data["controllers"].items()
             if found["best"]]
    sub = level + 1
    blocks = [
        Heading(title or f"scara-cosim tune: {data['name']}", level),
        Text(f"Every controller tuned on the same budget, {data['budget']} trials, seed "
             f"{data['seed']}; objective {data['objective']}. The untuned gains (the "
             "paper's, ours where it prints none, a law not the paper's: its defaults) ran "
             "through the same evaluation. "
             f"{_limits(data.get('tau'))} The tolerated FP is the FP search's "
             "(docs/experiments.md) under the same limits."),
        Heading("The paper's gains against the tuned ones", sub),
        Table(("controller", "gains from", "gains", "ISE", "ITSE", "robustness", "P(success)",
               "tolerated FP", "feasible"), tuple(rows)),
        Heading("Rerun the best", sub),
        *([Text(f"`{line}`") for line in lines] or [Text("No controller has a feasible trial.")]),
        *([Text("These reruns are unclipped: the torque limits are no option of `run`.")]
          if lines and data.get("tau") is not None else []),
    ]
    if pareto is not None:
        blocks += [Heading("Tracking against robustness", sub),
                   Figure(pareto, "Tracking against robustness: every feasible trial, the "
                          "Pareto front, the untuned gains (stars)"),
                   Text("Further left tracks better, lower is more robust; a star above and "
                        "right of its line gave up both for nothing (docs/tuning.md).")]
    return blocks


def write_tune_report(out: Path, data: Mapping) -> dict[str, Path]:
    """``report.html`` (and ``pareto.png`` when the study has two objectives) in ``out``."""
    files = {}
    two = any(t.get("robustness") is not None for found in data["controllers"].values()
              for t in found["trials"])
    if two:
        files["pareto"] = plot_pareto(data, Path(out) / "pareto.png")
    page = Path(out) / "report.html"
    page.write_text(to_html(tune_blocks(data, files.get("pareto")), f"tune: {data['name']}"),
                    encoding="utf-8")
    files["report"] = page
    return files
