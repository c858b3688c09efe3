"""Figures like the paper's 3-6 (tracking in the plane, x/y errors vs time), drawn from run results."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from scara_cosim.sim import RunResult
from scara_cosim.study.specs import short_label, study_labels

from .figure_file import new_figure, save_figure
from .legends import legend_below, legend_beside

__all__ = ["plot_tracking", "plot_errors", "plot_fp_search"]

_THIN = 10  # plot every 10th sample: 100 Hz is plenty for the flower's slow signals


def _label(name: str, labels: Mapping[str, str] | None = None) -> str:
    """``labels[name]``, else the study's label of that key, else the key itself."""
    if labels and name in labels:
        return labels[name]
    return study_labels().get(name, name)


def _title(res: RunResult, label: str) -> str:
    text = label
    if res.fp != 1.0:
        text += f", FP = {res.fp:g}"
    if res.status != "ok":
        text += f" (diverged at {res.t_fail:.3g} s)"
    return text


def plot_tracking(results: Mapping[str, RunResult], path: str | Path,
                  title: str = "Trajectory tracking",
                  labels: Mapping[str, str] | None = None) -> Path:
    """Reference flower and end-effector path per controller, one panel each (Fig. 3, 5).

    Parameters
    ----------
    results : mapping
        Controller name to result.
    path : str or Path
        PNG to write.
    title : str
        Figure title.
    labels : mapping, optional
        Result key to panel name; the study's labels by default.
    """
    n = len(results)
    cols = min(n, 3)
    rows = -(-n // cols)
    fig = new_figure(figsize=(4.2 * cols, 4.0 * rows))
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax, (key, res) in zip(axes.flat, results.items()):
        log = res.log
        ax.plot(log.column("xd")[::_THIN], log.column("yd")[::_THIN], "k--", lw=1.0,
                label="reference")
        ax.plot(log.column("x")[::_THIN], log.column("y")[::_THIN], lw=1.0, label="robot")
        ax.set_title(_title(res, _label(key, labels)), fontsize=10)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    legend_below(fig, axes.flat[0], fontsize=8)  # under the panels: a path fills its own
    fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, path)


def plot_errors(results: Mapping[str, RunResult], path: str | Path,
                title: str = "Position errors", t_perturb: float | None = None,
                labels: Mapping[str, str] | None = None) -> Path:
    """x and y tracking errors vs time, one row per controller (Fig. 4, 6).

    Parameters
    ----------
    results : mapping
        Controller name to result.
    path : str or Path
        PNG to write.
    title : str
        Figure title.
    t_perturb : float, optional
        Marks the perturbation time with a vertical line.
    labels : mapping, optional
        Result key to row name; the study's labels by default.
    """
    n = len(results)
    fig = new_figure(figsize=(10, 2.2 * n))
    axes = fig.subplots(n, 2, squeeze=False, sharex=True)
    for row, (key, res) in zip(axes, results.items()):
        log = res.log
        for ax, err, axis in ((row[0], log.ex, "x"), (row[1], log.ey, "y")):
            ax.plot(log.t[::_THIN], err[::_THIN], lw=0.8)
            ax.set_ylabel(f"e{axis} (m)")
            ax.set_title(f"{_title(res, _label(key, labels))}: {axis} error", fontsize=9)
            ax.grid(True, alpha=0.3)
            if t_perturb is not None:
                ax.axvline(t_perturb, color="r", ls=":", lw=1.0)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, path)


def plot_fp_search(searches: Mapping[str, object], path: str | Path,
                   labels: Mapping[str, str] | None = None) -> Path:
    """Largest tolerated FP per controller beside the paper's and the ceilings (bar chart).

    ``searches`` maps keys to :class:`scara_cosim.study.robustness.FpSearchResult`; each carries
    the paper's value (None for a controller the paper does not have as configured).
    """
    names = list(searches)
    ours = [searches[n].fp_tolerated or 0.0 for n in names]
    paper = [searches[n].paper_fp or 0.0 for n in names]
    fig = new_figure(figsize=(7, 3.5))
    ax = fig.subplots()
    xs = range(len(names))
    ax.bar([x - 0.2 for x in xs], ours, width=0.4, label="ours")
    ax.bar([x + 0.2 for x in xs], paper, width=0.4, label="paper")
    ceiling = next(iter(searches.values())).global_ceiling if names else None
    if ceiling is not None:
        ax.axhline(ceiling, color="k", ls="--", lw=1.0, label=f"global ceiling {ceiling:.2f}")
    ax.set_xticks(list(xs), [short_label(_label(n, labels)) for n in names], fontsize=8,
                  rotation=15)
    ax.set_ylabel("largest tolerated FP")
    legend_beside(ax, fontsize=8)  # a bar of any height may stand where a legend would
    fig.tight_layout()
    return save_figure(fig, path)
