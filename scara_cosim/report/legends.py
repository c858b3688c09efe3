"""Legends that cover no data: placed outside the axes, and checked from matplotlib's own boxes."""

from __future__ import annotations

import warnings

import numpy as np

__all__ = ["LegendOverlapWarning", "legend_beside", "legend_below", "legend_overlaps"]


class LegendOverlapWarning(UserWarning):
    """A figure was written with a legend over some of its data."""


def legend_beside(ax, **kwargs):
    """The legend of ``ax`` to the right of its frame, top-aligned: never over its data.

    The saved figure grows to hold it (:func:`~.figure_file.save_figure` crops to what is
    drawn; a constrained layout narrows the axes instead).
    """
    return ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                     **kwargs)


def legend_below(fig, ax, **kwargs):
    """One legend for a figure of several panels, from the handles of ``ax``, under them all.

    A figure with a constrained layout makes room for it ("outside lower center"); other
    figures get it hanging below their bottom edge, which the cropped file includes.
    """
    from matplotlib.layout_engine import ConstrainedLayoutEngine

    handles, labels = ax.get_legend_handles_labels()
    kwargs.setdefault("ncol", max(1, min(len(labels), 4)))
    if isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine):
        return fig.legend(handles, labels, loc="outside lower center", **kwargs)
    return fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.0),
                      **kwargs)


def _radius(points: float, dpi: float) -> float:
    """Half a marker of ``points`` points wide, in pixels."""
    return 0.5 * points * dpi / 72.0


def _inside(xy: np.ndarray, box, pad: float = 0.0) -> bool:
    """Whether any finite point of ``xy`` (display coordinates) lies in ``box`` grown by ``pad``."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    xy = xy[np.isfinite(xy).all(axis=1)]
    return bool(np.any((xy[:, 0] > box.x0 - pad) & (xy[:, 0] < box.x1 + pad)
                       & (xy[:, 1] > box.y0 - pad) & (xy[:, 1] < box.y1 + pad)))


def _line_covered(line, box, dpi: float) -> bool:
    path = line.get_transform().transform_path(line.get_path())
    if line.get_linestyle() not in ("None", "", " ") and len(path.vertices) > 1:
        if path.intersects_bbox(box, filled=False):
            return True
    if line.get_marker() in (None, "None", "", " "):
        return False
    return _inside(path.vertices, box, _radius(line.get_markersize(), dpi))


def _collection_covered(collection, box, dpi: float) -> bool:
    offsets = collection.get_offsets()
    if len(offsets) and collection.get_offset_transform() is not None:
        # markers (a scatter): each at its offset, as wide as its size
        sizes = collection.get_sizes()
        pad = _radius(float(np.sqrt(np.max(sizes))), dpi) if len(sizes) else 0.0
        return _inside(collection.get_offset_transform().transform(offsets), box, pad)
    transform = collection.get_transform()
    return any(transform.transform_path(p).intersects_bbox(box, filled=False)
               for p in collection.get_paths())


def _patch_covered(patch, box, renderer) -> bool:
    from matplotlib.transforms import Bbox

    common = Bbox.intersection(patch.get_window_extent(renderer), box)
    return common is not None and common.width > 0 and common.height > 0


def _covered(artist, box, renderer, dpi: float) -> bool:
    from matplotlib.collections import Collection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    if isinstance(artist, Line2D):
        return _line_covered(artist, box, dpi)
    if isinstance(artist, Collection):
        return _collection_covered(artist, box, dpi)
    if isinstance(artist, Patch):
        return _patch_covered(artist, box, renderer)
    return False


def _label(artist, ax) -> str:
    """The artist's legend label, or that of the bars it belongs to, or its kind."""
    label = artist.get_label()
    if label.startswith("_"):
        label = next((c.get_label() for c in ax.containers if artist in c), label)
    return label if not label.startswith("_") else type(artist).__name__


def legend_overlaps(fig) -> list[str]:
    """Each data artist (line, markers, bar, collection) that a legend of ``fig`` covers.

    Computed as drawn: each legend's window extent against the artists' paths, points and
    patches transformed to display coordinates, both within the axes' frame where an
    artist is clipped to it (what lies outside is not drawn). One line per overlap, naming
    the legend's first entry, the artist's label and the axes' title; empty when none.
    The figure's layout must be done (after ``savefig`` or ``fig.canvas.draw()``).
    """
    from matplotlib.transforms import Bbox

    renderer = fig.canvas.get_renderer()
    legends = [lg for lg in [ax.get_legend() for ax in fig.axes] + list(fig.legends)
               if lg is not None and lg.get_visible()]
    found = []
    for legend in legends:
        box = legend.get_window_extent(renderer)
        texts = [t.get_text() for t in legend.get_texts()]
        for ax in (a for a in fig.axes if a.get_visible()):
            for artist in (*ax.lines, *ax.collections, *ax.patches):
                if not artist.get_visible():
                    continue
                region = Bbox.intersection(box, ax.bbox) if artist.get_clip_on() else box
                if region is not None and _covered(artist, region, renderer, fig.dpi):
                    found.append(f"the legend ({', '.join(texts[:1])}, ...) covers "
                                 f"{_label(artist, ax)} in the axes \"{ax.get_title()}\"")
    return found


def warn_of_overlaps(fig, name: str) -> None:
    """A :class:`LegendOverlapWarning` naming ``name`` for each overlap in ``fig``."""
    for problem in legend_overlaps(fig):
        warnings.warn(f"{name}: {problem}", LegendOverlapWarning, stacklevel=3)
