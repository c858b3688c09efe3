"""The comparison's figures: A's and B's tracking errors and paths overlaid, one axis per controller and signal."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from scara_cosim.report.figure_file import new_figure, save_figure

__all__ = ["plot_error_overlay", "plot_path_overlay"]

#: How A and B are drawn on every axis: the same colour for a controller, B dashed.
_STYLES = {"A": {"lw": 0.9}, "B": {"lw": 0.9, "ls": "--"}}


def plot_error_overlay(pairs: Mapping[str, tuple], path: str | Path, title: str) -> Path:
    """x and y errors against time, one row per controller, A and B on each axis.

    ``pairs`` maps a controller key to (A's log, B's log), DataFrames with ``time``,
    ``ex`` and ``ey``.
    """
    fig = new_figure(figsize=(10, 2.2 * len(pairs) + 0.6), layout="constrained")
    axes = fig.subplots(len(pairs), 2, squeeze=False, sharex=True)
    for row, (key, logs) in zip(axes, pairs.items()):
        for ax, column in zip(row, ("ex", "ey")):
            for side, log in zip(("A", "B"), logs):
                ax.plot(log["time"], log[column], label=side, **_STYLES[side])
            ax.set_title(f"{key}: {column[1]} error", fontsize=9)
            ax.set_ylabel(f"{column} (m)")
            ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    _legend_below(fig, axes[0][0])
    fig.suptitle(title)
    return save_figure(fig, path)


def plot_path_overlay(pairs: Mapping[str, tuple], path: str | Path, title: str) -> Path:
    """The end-effector paths in the plane, one axis per controller: A, B and the
    reference (A's ``xd``, ``yd``)."""
    n = len(pairs)
    cols = min(n, 3)
    rows = -(-n // cols)
    fig = new_figure(figsize=(4 * cols, 4 * rows + 0.5), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax, (key, logs) in zip(axes.flat, pairs.items()):
        ax.plot(logs[0]["xd"], logs[0]["yd"], color="0.6", lw=0.8, label="reference")
        for side, log in zip(("A", "B"), logs):
            ax.plot(log["x"], log["y"], label=side, **_STYLES[side])
        ax.set_title(key, fontsize=9)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    _legend_below(fig, axes[0][0])
    fig.suptitle(title)
    return save_figure(fig, path)


def _legend_below(fig, ax) -> None:
    """One legend for the figure, below the axes: inside an axis it would hide data."""
    fig.legend(*ax.get_legend_handles_labels(), loc="outside lower center", ncols=3,
               fontsize=8, frameon=False)
