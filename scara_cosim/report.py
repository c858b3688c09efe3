"""The Markdown summary of a reproduction: our Table 1 and FP search beside the paper's values."""

from __future__ import annotations

from collections.abc import Mapping

from .controllers import make_controller
from .figures import LABELS
from .master import RunResult
from .paper import PAPER_FP_TOLERATED, paper_row

__all__ = ["percent_difference", "table1_markdown", "robustness_markdown", "summary_markdown"]


def percent_difference(ours: float | None, paper: float | None) -> str:
    """``(ours - paper) / paper`` as "+12.3 %", or "-" when either is missing."""
    if ours is None or paper is None or paper == 0.0:
        return "-"
    return f"{100.0 * (ours - paper) / paper:+.1f} %"


def _num(v: float | None) -> str:
    return "-" if v is None else f"{v:.4g}"


def table1_markdown(results: Mapping[str, RunResult]) -> str:
    """Table 1 rows: per controller and index, ours, the paper's and the difference."""
    lines = ["| controller | status | index | axis | ours | paper | difference |",
             "|---|---|---|---|---|---|---|"]
    for name, res in results.items():
        paper = paper_row(name)
        for index in ("ise", "itse"):
            for axis in ("x", "y"):
                ours = getattr(res.metrics, f"{index}_{axis}") if res.metrics else None
                theirs = paper[index][axis] if paper else None
                lines.append(f"| {LABELS.get(name, name)} | {res.status} | {index.upper()} | "
                             f"{axis} | {_num(ours)} | {_num(theirs)} | "
                             f"{percent_difference(ours, theirs)} |")
    return "\n".join(lines)


def robustness_markdown(searches: Mapping[str, object]) -> str:
    """FP search rows: our largest tolerated FP, its bracket, the paper's, the ceilings."""
    lines = ["| controller | tolerated FP (ours) | first failing FP | paper | "
             "trajectory ceiling | global ceiling | monotone | wall time |",
             "|---|---|---|---|---|---|---|---|"]
    for name, s in searches.items():
        lines.append(
            f"| {LABELS.get(name, name)} | {_num(s.fp_tolerated)} | {_num(s.fp_failed)} | "
            f"{_num(PAPER_FP_TOLERATED.get(name))} | {s.trajectory_ceiling:.2f} | "
            f"{s.global_ceiling:.2f} | {'yes' if s.monotone else 'no'} | {s.wall_time:.1f} s |")
    return "\n".join(lines)


def _smcd_condition() -> str:
    roots = make_controller("smcd").error_dynamics_roots()[0]
    g = make_controller("smcd").gains()
    lp, li, ld = g["lp"][0], g["li"][0], g["ld"][0]
    return (f"The paper's SMCD surface (lp = {lp:g}, li = {li:g}, ld = {ld:g}) gives "
            f"lp^2 = {lp * lp:g} < 4 ld li = {4 * ld * li:g}: eq. 18's condition fails, the "
            f"roots {roots[0]:.3g}, {roots[1]:.3g} are complex and lightly damped, so the "
            "error on the surface rings instead of decaying monotonically.")


def summary_markdown(table1: Mapping[str, RunResult], searches: Mapping[str, object] | None,
                     quick: bool, experiment2: Mapping[str, RunResult] | None = None) -> str:
    """Whole ``summary.md``."""
    parts = ["# scara-cosim reproduction summary", ""]
    if quick:
        parts += ["**Quick mode**: runs shortened tenfold (13 s; 26 s with the perturbation "
                  "at 13 s). The numbers are not comparable with the paper's.", ""]
    parts += ["## Table 1 (experiment 1, no perturbation)", "",
              "Start at rest at q = (0, 0) (SPEC 4), 1 ms zero-order hold, indexes by the "
              "trapezoidal rule on the communication points.", "",
              table1_markdown(table1), ""]
    ranking = sorted((r for r in table1.values() if r.metrics),
                     key=lambda r: r.metrics.ise_x + r.metrics.ise_y)
    parts += ["Ranking by ISE_x + ISE_y (best first): "
              + ", ".join(LABELS.get(r.controller, r.controller) for r in ranking) + ".", ""]
    if experiment2:
        parts += ["## Experiment 2 at the paper's FP values", "",
                  "| controller | FP | status | t_fail | ISE x | ISE y |", "|---|---|---|---|---|---|"]
        for name, r in experiment2.items():
            m = r.metrics
            parts.append(f"| {LABELS.get(name, name)} | {r.fp:g} | {r.status} | "
                         f"{_num(r.t_fail)} | {_num(m.ise_x if m else None)} | "
                         f"{_num(m.ise_y if m else None)} |")
        parts.append("")
    if searches:
        crit = next(iter(searches.values())).criterion
        tol = next(iter(searches.values())).tol
        parts += ["## Largest tolerated FP (experiment 2)", "",
                  f"Tolerated: the run completes, the state stays finite, det M > 0 along the "
                  f"trajectory, and the error norm stays below {crit.error_bound} m after the "
                  f"perturbation. Coarse scan then bisection to {tol} in FP on [1, trajectory "
                  "ceiling].", "", robustness_markdown(searches), ""]
    parts += ["## Notes", "", "- " + _smcd_condition(),
              "- Figures: fig3_tracking.png, fig4_errors.png (experiment 1); "
              "fig5_tracking_perturbed.png, fig6_errors_perturbed.png (experiment 2).", ""]
    return "\n".join(parts)
