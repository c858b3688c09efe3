"""The arm animation drawn with matplotlib and written as GIF (Pillow) or MP4 (imageio-ffmpeg's ffmpeg)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .arm_frames import ArmFrames

__all__ = ["ANIMATION_DPI", "ANIMATION_SUFFIXES", "write_animation_video", "write_arm_animation"]

#: Resolution of a GIF's or MP4's frames; a panel is 4 x 4 in, 320 x 320 px (even, as
#: H.264's 4:2:0 sampling needs), its torque bars in the bottom fifth.
ANIMATION_DPI = 80
_PANEL_INCHES = (4.0, 4.0)


def _grid(n: int) -> tuple[int, int]:
    """Rows and columns of ``n`` panels: one row up to three, four as 2 x 2, then rows of three."""
    cols = n if n <= 3 else 2 if n == 4 else 3
    return math.ceil(n / cols), cols


def _panel(ax, bars_ax, frames: ArmFrames, panel):
    """Draw one panel's still parts (the plane in ``ax``, the torque bars in ``bars_ax``
    below it); returns the artists each frame moves and its data."""
    from matplotlib.ticker import NullLocator

    x0, x1, y0, y1 = frames.bounds()
    pad = 0.05 * max(x1 - x0, y1 - y0)
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_aspect("equal")
    ax.set_title(panel.label, fontsize=9)
    ax.tick_params(labelsize=7)
    ax.set_xlabel("x (m)", fontsize=8, labelpad=1)
    ax.set_ylabel("y (m)", fontsize=8)
    ax.plot(*frames.flower.T, color="0.6", ls="--", lw=0.8)
    path, = ax.plot([], [], color="tab:blue", lw=1.0)
    arm, = ax.plot([], [], "-o", color="0.2", lw=3, ms=6, mfc="white", solid_capstyle="round")
    target, = ax.plot([], [], "o", color="tab:red", ms=4)
    note = ax.text(0.5, 0.02, "", transform=ax.transAxes, ha="center", fontsize=8,
                   color="darkred")
    bars = bars_ax.barh([1, 0], [0.0, 0.0], color="tab:orange")
    # a log scale beyond 1 N.m, shared by every panel: 1 N.m and 1000 N.m both show
    bars_ax.set_xscale("symlog", linthresh=1.0)
    bars_ax.set_xlim(-frames.torque_scale, frames.torque_scale)
    bars_ax.xaxis.set_minor_locator(NullLocator())  # symlog's many minor ticks cost each frame
    bars_ax.set_yticks([1, 0], ["τ1", "τ2"], fontsize=7)
    bars_ax.tick_params(axis="x", labelsize=6)
    bars_ax.axvline(0.0, color="0.5", lw=0.6)
    bars_ax.set_xlabel("torque (N·m)", fontsize=6, labelpad=1)
    elbow, tip = frames.elbow(panel), frames.tip(panel)
    return dict(panel=panel, path=path, arm=arm, target=target, note=note, bars=bars,
                elbow=elbow, tip=tip)


def _update(k: int, frames: ArmFrames, drawn: list[dict], clock) -> None:
    """Move every panel's artists to frame ``k``."""
    t = frames.times[k]
    for d in drawn:
        (ex, ey), (tx, ty) = d["elbow"][k], d["tip"][k]
        d["arm"].set_data([0.0, ex, tx], [0.0, ey, ty])
        d["path"].set_data(d["tip"][:k + 1, 0], d["tip"][:k + 1, 1])
        d["target"].set_data([d["panel"].target[k, 0]], [d["panel"].target[k, 1]])
        for bar, tau in zip(d["bars"], d["panel"].torque[k]):
            bar.set_width(float(np.clip(tau, -frames.torque_scale, frames.torque_scale)))
        ended = t > d["panel"].t_last
        d["note"].set_text(f"run ended at {d['panel'].t_last:.2f} s" if ended else "")
    clock.set_text(f"t = {t:.2f} s")


def _rendered(fig, drawn: list[dict], clock, frames: ArmFrames):
    """Each frame's pixels (rows, columns, RGB): the still parts (axes, ticks, the flower)
    drawn once, then per frame only what moves, drawn over them (matplotlib's blitting:
    a whole figure drawn for each frame, as matplotlib's writers do, took 5 times as long)."""
    moving = [clock] + [a for d in drawn
                        for a in (d["path"], d["arm"], d["target"], d["note"], *d["bars"])]
    for artist in moving:
        artist.set_animated(True)  # left out of the still picture
    canvas = fig.canvas
    canvas.draw()
    still = canvas.copy_from_bbox(fig.bbox)
    for k in range(len(frames.times)):
        canvas.restore_region(still)
        _update(k, frames, drawn, clock)
        for artist in moving:
            fig.draw_artist(artist)
        yield np.array(canvas.buffer_rgba())[..., :3]


def _write_gif(path: Path, images, fps: int) -> None:
    """A looping GIF with Pillow, each frame with a palette of its own."""
    from PIL import Image

    # the fast octree palette: a tenth of the default's time, the colours of a line drawing kept
    first, *rest = (Image.fromarray(rgb).quantize(method=Image.Quantize.FASTOCTREE)
                    for rgb in images)
    first.save(path, save_all=True, append_images=rest, duration=round(1000 / fps), loop=0)


def _write_mp4(path: Path, images, fps: int) -> None:
    """An H.264 MP4 (4:2:0, as players expect) with the ffmpeg that imageio-ffmpeg's wheel
    ships: no system ffmpeg needed."""
    import imageio_ffmpeg

    writer = None
    try:
        for rgb in images:
            if writer is None:
                writer = imageio_ffmpeg.write_frames(
                    str(path), (rgb.shape[1], rgb.shape[0]), fps=fps, codec="libx264",
                    pix_fmt_out="yuv420p", macro_block_size=1, ffmpeg_log_level="error")
                writer.send(None)  # starts ffmpeg
            writer.send(np.ascontiguousarray(rgb))
    finally:
        if writer is not None:
            writer.close()


def write_animation_video(frames: ArmFrames, path: str | Path, title: str) -> Path:
    """Write the animation as a GIF or an MP4, by ``path``'s suffix; returns ``path``.

    Raises
    ------
    ValueError
        If the suffix is neither ``.gif`` nor ``.mp4``.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"{path}: a video is .gif or .mp4")
    from .figure_file import new_figure

    rows, cols = _grid(len(frames.panels))
    # each panel's row of the grid is its plane, the next its torque bars
    fig = new_figure(dpi=ANIMATION_DPI, layout="constrained",
                     figsize=(_PANEL_INCHES[0] * cols, _PANEL_INCHES[1] * rows))
    axes = fig.subplots(2 * rows, cols, squeeze=False,
                        gridspec_kw={"height_ratios": [4, 1] * rows})
    planes, bars = list(axes[0::2].flat), list(axes[1::2].flat)
    drawn = [_panel(ax, bar, frames, p) for ax, bar, p in zip(planes, bars, frames.panels)]
    for ax in planes[len(drawn):] + bars[len(drawn):]:
        ax.set_visible(False)
    clock = fig.suptitle("t = 0.00 s", fontsize=10)
    fig.text(0.01, 0.99, title, fontsize=8, va="top")
    fig.canvas.draw()  # the layout made once: frames then only move artists
    fig.set_layout_engine("none")
    write = _write_gif if suffix == ".gif" else _write_mp4
    write(path, _rendered(fig, drawn, clock, frames), frames.fps)
    return path


#: The files an animation is written as, by suffix.
ANIMATION_SUFFIXES = (".html", ".gif", ".mp4")


def write_arm_animation(frames: ArmFrames, path: str | Path, title: str, caption: str) -> Path:
    """Write the animation to ``path`` as its suffix says: a self-contained HTML page
    (:mod:`~scara_cosim.report.animation_html`), a GIF or an MP4; returns ``path``.

    Raises
    ------
    ValueError
        If the suffix is none of :data:`ANIMATION_SUFFIXES`.
    """
    path = Path(path)
    if path.suffix.lower() == ".html":
        from .animation_html import write_animation_html

        return write_animation_html(frames, path, title, caption)
    return write_animation_video(frames, path, title)
