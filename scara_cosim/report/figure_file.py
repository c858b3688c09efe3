"""Making and writing a figure: outside pyplot, one resolution and one crop for every figure the project draws."""

from __future__ import annotations

import sys
from pathlib import Path

from .legends import warn_of_overlaps

__all__ = ["FIGURE_DPI", "new_figure", "save_figure"]

#: Resolution in dots per inch of every figure file (report, sweep, analysis, forensics).
FIGURE_DPI = 110


def new_figure(**kwargs):
    """A :class:`matplotlib.figure.Figure` of its own, drawn by the Agg canvas.

    Not pyplot's: no backend is selected (a notebook's inline figures, a desktop user's
    windows stay as they were) and the figure is in no figure manager, so nothing holds
    it once its caller lets it go. ``kwargs`` are ``Figure``'s (``figsize``, ``layout``);
    ``fig.subplots`` then gives the axes as ``plt.subplots`` would. In a notebook the
    figure shows itself as a cell's value.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)  # attaches itself: fig.canvas.draw() and the renderer work
    return fig


def save_figure(fig, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` at :data:`FIGURE_DPI`, cropped to what is drawn.

    A legend over some of the data, as drawn, is a :class:`~.legends.LegendOverlapWarning`
    (the check costs no drawing: it reads the layout ``savefig`` made). A figure of
    pyplot's (a caller's own) is closed, so that a long drawing process does not hold
    every figure it has drawn; one of :func:`new_figure` is in no manager to close.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    path = Path(path)
    if not hasattr(fig.canvas, "get_renderer"):
        FigureCanvasAgg(fig)  # a bare Figure(): the overlap check reads Agg's renderer
    fig.savefig(path, dpi=FIGURE_DPI, bbox_inches="tight")
    warn_of_overlaps(fig, path.name)
    pyplot = sys.modules.get("matplotlib.pyplot")  # only a loaded pyplot can hold figures
    if pyplot is not None:
        pyplot.close(fig)
    return path
