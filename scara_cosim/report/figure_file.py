"""Writing a figure to its file: one resolution and one crop for every figure the project draws."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)

from .legends import warn_of_overlaps  # noqa: E402

__all__ = ["FIGURE_DPI", "save_figure"]

#: Resolution in dots per inch of every figure file (report, sweep, analysis, forensics).
FIGURE_DPI = 110


def save_figure(fig, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` at :data:`FIGURE_DPI`, cropped to what is drawn, and close it.

    A legend over some of the data, as drawn, is a :class:`~.legends.LegendOverlapWarning`
    (the check costs no drawing: it reads the layout ``savefig`` made). Closing keeps a
    long drawing process from holding every figure it has drawn.
    """
    path = Path(path)
    fig.savefig(path, dpi=FIGURE_DPI, bbox_inches="tight")
    warn_of_overlaps(fig, path.name)
    plt.close(fig)
    return path
