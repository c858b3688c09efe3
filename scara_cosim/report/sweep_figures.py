"""Figures of a sweep summary (drawing only): success probability with intervals, ECDFs of ISE."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from scara_cosim.study.specs import short_label

from .figure_file import new_figure, save_figure
from .legends import legend_beside

__all__ = ["plot_success", "plot_ise_ecdf"]


def plot_success(summary: Mapping, path: str | Path) -> Path:
    """P(success) per controller with its 95 % Wilson interval as error bars."""
    rows = [c for c in summary["controllers"] if c["runs"]]
    fig = new_figure(figsize=(7, 3.4))
    ax = fig.subplots()
    xs = range(len(rows))
    p = [c["p_success"] for c in rows]
    lo = [c["p_success"] - c["wilson95"][0] for c in rows]
    hi = [c["wilson95"][1] - c["p_success"] for c in rows]
    ax.bar(list(xs), p, width=0.6, color="tab:blue", alpha=0.8)
    ax.errorbar(list(xs), p, yerr=[lo, hi], fmt="none", ecolor="k", capsize=4, lw=1.0)
    ax.set_xticks(list(xs), [short_label(c["label"]) for c in rows], fontsize=8, rotation=15)
    ax.set_ylim(0.0, 1.05)
    ax.set_ylabel("P(success)")
    ax.set_title(f"{summary['name']}: success with 95 % Wilson intervals", fontsize=10)
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)


def plot_ise_ecdf(summary: Mapping, path: str | Path) -> Path:
    """ECDF of ISE_x + ISE_y per controller; runs that stopped early count as +inf."""
    fig = new_figure(figsize=(7, 3.8))
    ax = fig.subplots()
    for c in summary["controllers"]:
        e = c.get("ecdf") or {}
        if e.get("ise"):
            ax.step(e["ise"], e["p"], where="post", lw=1.2, label=short_label(c["label"]))
    ax.set_xscale("log")
    ax.set_ylim(0.0, 1.02)
    ax.set_xlabel("ISE_x + ISE_y (m^2 s)")
    ax.set_ylabel("fraction of runs")
    ax.set_title("ECDF of ISE (a curve below 1 at the right: runs that stopped early)",
                 fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        legend_beside(ax, fontsize=8)  # the curves span the whole frame
    fig.tight_layout()
    return save_figure(fig, path)
