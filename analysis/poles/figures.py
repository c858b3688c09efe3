"""Figures of the pole analysis (matplotlib, outside pyplot): they draw result dataclasses, they compute nothing."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from scara_cosim.report import new_figure, save_figure
from scara_cosim.report.legends import legend_beside

if TYPE_CHECKING:
    # types only: the drawing process need not load python-control to draw them
    from scara_cosim.analysis.linear.fp_stability import FpSweep, StabilityLimit
    from scara_cosim.analysis.linear.linearisation import ControllerPoles

__all__ = ["plot_pole_maps", "plot_pole_migration", "plot_max_real_vs_fp"]


def _grid(n: int) -> tuple[int, int]:
    cols = min(n, 3)
    return math.ceil(n / cols), cols


def _save(fig, path: str | Path | None):
    # without a path the caller keeps the open figure (to show or change it)
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_pole_maps(poles: Mapping[str, ControllerPoles], path: str | Path | None = None):
    """One pole map per controller, the poles of every linearisation point overlaid.

    Parameters
    ----------
    poles : mapping of str to ControllerPoles
        Nominal (or any single-FP) results by controller.
    path : str or Path, optional
        Where to write the PNG; the figure is closed then.

    Returns
    -------
    matplotlib.figure.Figure
    """
    rows, cols = _grid(len(poles))
    fig = new_figure(figsize=(4.6 * cols, 3.8 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax, (name, cp) in zip(axes.flat, poles.items()):
        t = np.concatenate([np.full(p.poles.size, p.t) for p in cp.points])
        z = cp.all_poles()
        sc = ax.scatter(z.real, z.imag, c=t, cmap="viridis", s=14, marker="x")
        ax.axvline(0.0, color="k", lw=0.6)
        ax.axhline(0.0, color="k", lw=0.4)
        ax.set_title(f"{name} (FP = {cp.fp:g}, {len(cp.points)} points)")
        ax.set_xlabel("Re (1/s)")
        ax.set_ylabel("Im (rad/s)")
        ax.grid(True, alpha=0.3)
        fig.colorbar(sc, ax=ax, label="t on the flower (s)")
    for ax in list(axes.flat)[len(poles):]:
        ax.set_visible(False)
    fig.suptitle("Frozen-time closed-loop poles along the flower (nominal plant)")
    return _save(fig, path)


def plot_pole_migration(sweeps: Mapping[str, FpSweep], path: str | Path | None = None):
    """Poles of every point against the plant's FP, one complex-plane panel per controller.

    Parameters
    ----------
    sweeps : mapping of str to FpSweep
    path : str or Path, optional
        Where to write the PNG.
    """
    rows, cols = _grid(len(sweeps))
    fig = new_figure(figsize=(4.6 * cols, 3.8 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax, (name, sw) in zip(axes.flat, sweeps.items()):
        zs = [cp.all_poles() for cp in sw.poles]
        fp = np.concatenate([np.full(z.size, f) for z, f in zip(zs, sw.fps)])
        z = np.concatenate(zs)
        sc = ax.scatter(z.real, z.imag, c=fp, cmap="plasma", s=8)
        ax.axvline(0.0, color="k", lw=0.6)
        ax.set_title(name)
        ax.set_xlabel("Re (1/s)")
        ax.set_ylabel("Im (rad/s)")
        ax.grid(True, alpha=0.3)
        fig.colorbar(sc, ax=ax, label="FP")
    for ax in list(axes.flat)[len(sweeps):]:
        ax.set_visible(False)
    fig.suptitle("Pole migration with the plant's FP (controllers keep the nominal model)")
    return _save(fig, path)


def plot_max_real_vs_fp(sweeps: Mapping[str, FpSweep],
                        limits: Mapping[str, StabilityLimit] | None = None,
                        path: str | Path | None = None):
    """Largest real part over the flower against FP, with each linear limit marked.

    Parameters
    ----------
    sweeps : mapping of str to FpSweep
    limits : mapping of str to StabilityLimit, optional
    path : str or Path, optional
        Where to write the PNG.
    """
    fig = new_figure(figsize=(6.5, 4.0))
    ax = fig.subplots()
    for name, sw in sweeps.items():
        line, = ax.plot(sw.fps, sw.max_real, marker="o", ms=3, label=name)
        lim = (limits or {}).get(name)
        if lim is not None and lim.fp_limit is not None:
            ax.axvline(lim.fp_limit, color=line.get_color(), ls=":", lw=1)
    ax.axhline(0.0, color="k", lw=0.8)
    if limits:
        ceiling = next(iter(limits.values())).ceiling
        ax.axvline(ceiling, color="k", ls="--", lw=0.8, label=f"M ceiling {ceiling:.2f}")
    ax.set_xlabel("FP")
    ax.set_ylabel("max Re(pole) over the flower (1/s)")
    ax.grid(True, alpha=0.3)
    legend_beside(ax, fontsize=8)
    return _save(fig, path)
