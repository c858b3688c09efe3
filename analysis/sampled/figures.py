"""Figures of the sampled-data analysis (matplotlib, outside pyplot): |z| against dt, margins against FP, one joint loop's Bode and Nyquist plots."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from scara_cosim.report import new_figure, save_figure
from scara_cosim.report.legends import legend_below

if TYPE_CHECKING:
    from scara_cosim.analysis.sampled.loops import SampledResult

__all__ = ["plot_radius_vs_dt", "plot_margins_vs_fp", "plot_joint_loop"]


def _save(fig, path: str | Path | None):
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_radius_vs_dt(nominal: Mapping[str, SampledResult], run_dt: float,
                      path: str | Path | None = None):
    """Left: the largest |z| over the flower against dt, with each dt limit. Right: the
    same as the equivalent continuous rate ln|z| / dt, which tends to the continuous
    loop's largest real part as dt goes to 0."""
    fig = new_figure(figsize=(11.5, 4.2), layout="constrained")
    ax, rate = fig.subplots(1, 2)
    for i, (name, result) in enumerate(nominal.items()):
        color = f"C{i}"
        grid, radii = result.dt_scan
        ax.loglog(grid, radii, color=color, label=name)
        rate.semilogx(grid, np.log(radii) / grid, color=color, label=name)
        if result.dt_limit.limit is not None:
            ax.axvline(result.dt_limit.limit, color=color, ls=":", lw=1.0)
    for a in (ax, rate):
        a.axvline(run_dt, color="k", lw=0.8, ls="--")
        a.grid(True, which="both", alpha=0.3)
        a.set_xlabel("sample time dt (s)")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_ylabel("largest |z| over the flower")
    ax.set_title("sampled loop (dotted: each dt limit; dashed: the run's dt)")
    rate.axhline(0.0, color="k", lw=0.8)
    rate.set_ylim(-8.0, 8.0)
    rate.set_ylabel("ln|z|max / dt (1/s)")
    rate.set_title("equivalent continuous rate")
    legend_below(fig, ax, fontsize=8)  # one legend for both panels, under them
    return _save(fig, path)


def plot_margins_vs_fp(sweeps: Mapping[str, Sequence[SampledResult]],
                       path: str | Path | None = None):
    """The worst gain margin (dB, the smaller joint's), phase margin (deg) and disk margin
    over the flower against FP, plant perturbed, controllers nominal."""
    fig = new_figure(figsize=(14.0, 4.0), layout="constrained")
    axes = fig.subplots(1, 3)
    for i, (name, results) in enumerate(sweeps.items()):
        found = [r for r in results if r.at[0].margins is not None]
        fps = [r.fp for r in found]
        margins = [r.at[0].margins for r in found]
        gain = [20.0 * np.log10(min(m.gain)) for m in margins]
        phase = [min(m.phase) for m in margins]
        disk = [m.disk for m in margins]
        for ax, values in zip(axes, (gain, phase, disk)):
            ax.plot(fps, values, "o-", color=f"C{i}", ms=3, label=name)
    for ax, label in zip(axes, ("gain margin (dB, worse joint)", "phase margin (deg, worse "
                                "joint)", "disk margin alpha")):
        ax.set_xlabel("plant FP")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[2].set_yscale("log")
    legend_below(fig, axes[0], fontsize=8)
    fig.suptitle("worst margins over the flower at the run's dt")
    return _save(fig, path)


def plot_joint_loop(nominal: Mapping[str, SampledResult], path: str | Path | None = None):
    """Bode (magnitude, phase) and Nyquist plots of joint 1's loop, the other joint
    closed, at each controller's point of smallest disk margin."""
    fig = new_figure(figsize=(14.0, 4.2), layout="constrained")
    axes = fig.subplots(1, 3)
    mag, phase, nyquist = axes
    for i, (name, result) in enumerate(nominal.items()):
        loop = result.joint_loop
        if loop is None:
            continue
        label = f"{name} (t = {loop.t:.1f} s)"
        mag.semilogx(loop.omega, 20.0 * np.log10(np.abs(loop.response)), color=f"C{i}",
                     label=label)
        phase.semilogx(loop.omega, np.degrees(np.unwrap(np.angle(loop.response))),
                       color=f"C{i}")
        nyquist.plot(loop.response.real, loop.response.imag, color=f"C{i}")
        nyquist.plot(loop.response.real, -loop.response.imag, color=f"C{i}", ls=":", lw=0.8)
    mag.axhline(0.0, color="k", lw=0.8)
    mag.set_ylabel("|L| (dB)")
    phase.set_ylabel("phase of L (deg)")
    for ax in (mag, phase):
        ax.set_xlabel("frequency (rad/s), to the Nyquist frequency")
        ax.grid(True, which="both", alpha=0.3)
    nyquist.plot([-1.0], [0.0], "k+", ms=10)
    nyquist.set_xlim(-3.0, 1.5)
    nyquist.set_ylim(-2.5, 2.5)
    nyquist.set_aspect("equal")
    nyquist.set_xlabel("Re L")
    nyquist.set_ylabel("Im L")
    nyquist.set_title("Nyquist (near -1)")
    nyquist.grid(True, alpha=0.3)
    legend_below(fig, mag, fontsize=7)
    fig.suptitle("joint 1's loop broken at its torque, joint 2 closed, sampled at the run's dt")
    return _save(fig, path)
