"""The figure of one run (``run --plot``): joint angles, joint errors and torques against time."""

from __future__ import annotations

from pathlib import Path

from scara_cosim.sim import SignalLog

__all__ = ["RUN_PLOT_INCHES", "run_figure", "plot_run"]

#: Width and height of the figure in inches; at the figures' 110 dpi the PNG is 990 x 880 px
#: (written uncropped, so its size is this one).
RUN_PLOT_INCHES = (9.0, 8.0)

# (row title, y label, [(column, legend label, style)]) of the three rows
_ROWS = (
    ("joint angles", "angle (rad)", (("q1", "q1", "-"), ("q2", "q2", "-"),
                                     ("q1d", "q1 reference", "--"),
                                     ("q2d", "q2 reference", "--"))),
    ("joint errors", "error (rad)", (("e1", "e1 = q1d - q1", "-"),
                                     ("e2", "e2 = q2d - q2", "-"))),
    ("joint torques", "torque (N·m)", (("tau1", "tau1", "-"), ("tau2", "tau2", "-"))),
)


def run_figure(log: SignalLog, title: str):
    """The three rows of axes of one run's log (every sample), as a matplotlib Figure."""
    from .figure_file import new_figure

    fig = new_figure(figsize=RUN_PLOT_INCHES, layout="constrained")
    axes = fig.subplots(len(_ROWS), 1, sharex=True)
    t = log.column("time")
    for ax, (name, ylabel, lines) in zip(axes, _ROWS):
        for i, (column, label, style) in enumerate(lines):
            ax.plot(t, log.column(column), style, color=f"C{i % 2}", lw=1.0, label=label)
        ax.set_title(name, fontsize=10)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title)
    return fig


def plot_run(log: SignalLog, path: str | Path, title: str) -> Path:
    """Write :func:`run_figure` as a PNG of :data:`RUN_PLOT_INCHES` at the figures' dpi."""
    from .figure_file import FIGURE_DPI

    path = Path(path)
    run_figure(log, title).savefig(path, dpi=FIGURE_DPI)
    return path
