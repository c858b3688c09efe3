"""Figure of the forensics: each hypothesis' residuals against the paper's four indexes, per row."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

from scara_cosim.report import new_figure, save_figure
from scara_cosim.report.legends import legend_below
from scara_cosim.study import PAPER_LABELS

__all__ = ["plot_residuals"]

_INDEXES = (("ise", "x", "ISE x", "o"), ("ise", "y", "ISE y", "s"),
            ("itse", "x", "ITSE x", "^"), ("itse", "y", "ITSE y", "v"))


def plot_residuals(data: Mapping, path: Path, per_row: int = 12) -> Path:
    """One panel per row: log10(ours / paper) of each index, for its best hypotheses.

    That is the fitted residual (over ln 10): 0 is the paper's value, +-1 a factor 10.
    Hypotheses are sorted by max |rel error| (best at the top, ``per_row`` of them); the
    row's chosen explanation is drawn in bold.
    """
    rows = list(data["rows"])
    fig = new_figure(figsize=(9.0, 2.4 + 0.32 * per_row * len(rows)))
    axes = fig.subplots(len(rows), 1, squeeze=False)
    for ax, row in zip(axes[:, 0], rows):
        mine = [h for h in data["hypotheses"] if h["row"] == row
                and h["max_abs_rel_error"] is not None]
        mine.sort(key=lambda h: h["max_abs_rel_error"])
        mine = mine[:per_row][::-1]
        best = data["rows"][row]["best"]
        for kind, axis, label, marker in _INDEXES:
            ax.scatter([math.log10(1.0 + h["rel_error"][kind][axis]) for h in mine],
                       range(len(mine)), marker=marker, label=label, s=22)
        ax.set_yticks(range(len(mine)))
        ax.set_yticklabels([f"{h['name']} ({h['n_free']})" for h in mine], fontsize=7)
        for tick, h in zip(ax.get_yticklabels(), mine):
            if h["name"] == best:
                tick.set_fontweight("bold")
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set_title(f"{PAPER_LABELS.get(row, row)}: log10(ours / paper) "
                     "(free parameters in brackets)", fontsize=9)
        ax.grid(True, axis="x", alpha=0.3)
    legend_below(fig, axes[0, 0], fontsize=7, ncol=4)  # markers reach every corner
    fig.tight_layout()
    return save_figure(fig, path)
