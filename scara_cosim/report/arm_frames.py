"""The frames of an arm animation: runs' signal logs sampled at the playback rate, with the arm's geometry."""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from scara_cosim.model import FlowerTrajectory, nominal_parameters

__all__ = ["ArmRun", "ArmFrames", "PanelFrames", "SignalLogError", "arm_frames", "read_log_csv",
           "frame_count", "default_duration", "DEFAULT_FPS", "MAX_DURATION", "MAX_FRAMES"]

#: Frames per second of the playback, unless asked otherwise.
DEFAULT_FPS = 20
#: The longest playback by default, in s: a 130 s run plays in 20 s (400 frames at 20 fps).
MAX_DURATION = 20.0
#: More frames than this are refused: an HTML page stays well under 1 MB, a GIF in minutes.
MAX_FRAMES = 3000
#: The columns of a signal log an animation reads (docs/result-files.md#signal-logs-csv).
NEEDED = ("time", "q1", "q2", "tau1", "tau2", "xd", "yd")
#: Points of the whole flower drawn behind each panel.
_FLOWER_POINTS = 600


class SignalLogError(ValueError):
    """A file that is no signal log the animation can read; the message names it."""


@dataclasses.dataclass(frozen=True)
class ArmRun:
    """One run as the animation sees it: its samples in time, joint angles, torques, target.

    Build it with :meth:`from_signals` from a :class:`~scara_cosim.sim.SignalLog`'s
    ``column`` or the columns of a CSV signal log.
    """

    label: str
    t: np.ndarray          # (N,) s
    q: np.ndarray          # (N, 2) rad
    torque: np.ndarray     # (N, 2) N.m
    target: np.ndarray     # (N, 2) reference (xd, yd), m

    @classmethod
    def from_signals(cls, label: str, column: Callable[[str], np.ndarray]) -> "ArmRun":
        """The run of ``column(name)`` for the names of the CSV header (time, q1, ...)."""
        def pair(a: str, b: str) -> np.ndarray:
            return np.column_stack((column(a), column(b))).astype(float)

        return cls(label, np.asarray(column("time"), float), pair("q1", "q2"),
                   pair("tau1", "tau2"), pair("xd", "yd"))


@dataclasses.dataclass(frozen=True)
class PanelFrames:
    """One panel of the animation: its run's state at each frame's time."""

    label: str
    q: np.ndarray          # (F, 2)
    torque: np.ndarray     # (F, 2)
    target: np.ndarray     # (F, 2)
    t_last: float          # the run's last sample: a diverged run holds its last pose


@dataclasses.dataclass(frozen=True)
class ArmFrames:
    """Every panel at the same frame times, with what each frame draws besides the runs."""

    times: np.ndarray      # (F,) simulated time of each frame, s
    fps: int
    panels: tuple[PanelFrames, ...]
    l1: float
    l2: float
    flower: np.ndarray     # (M, 2) the whole reference flower, m
    torque_scale: float    # the largest |torque| of any panel's frames, N.m (bars share it)

    def elbow(self, panel: PanelFrames) -> np.ndarray:
        """The elbow joint's position at each frame, (F, 2) m (the base is at the origin)."""
        q1 = panel.q[:, 0]
        return self.l1 * np.column_stack((np.cos(q1), np.sin(q1)))

    def tip(self, panel: PanelFrames) -> np.ndarray:
        """The end effector's position at each frame, (F, 2) m (paper eq. 1)."""
        q12 = panel.q[:, 0] + panel.q[:, 1]
        return self.elbow(panel) + self.l2 * np.column_stack((np.cos(q12), np.sin(q12)))

    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the base, every link's end and the flower."""
        points = [np.zeros((1, 2)), self.flower]
        for p in self.panels:
            points += [self.elbow(p), self.tip(p)]
        allp = np.vstack(points)
        return (float(allp[:, 0].min()), float(allp[:, 0].max()),
                float(allp[:, 1].min()), float(allp[:, 1].max()))


def read_log_csv(path: str | Path) -> dict[str, np.ndarray]:
    """The columns of a CSV signal log (header row, comma separated) that the animation needs.

    Raises
    ------
    SignalLogError
        When the file cannot be read as a signal log, lacks a column, or has no sample.
    """
    path = Path(path)
    name = repr(str(path))
    try:
        with path.open(encoding="utf-8") as f:
            header = f.readline().strip().split(",")
            missing = [c for c in NEEDED if c not in header]
            if missing:
                raise SignalLogError(f"{name}: no signal log (no column {', '.join(missing)})")
            with warnings.catch_warnings():  # no sample: said below, in one line
                warnings.simplefilter("ignore", UserWarning)
                table = np.loadtxt(f, delimiter=",", ndmin=2,
                                   usecols=[header.index(c) for c in NEEDED])
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        if isinstance(exc, SignalLogError):
            raise
        raise SignalLogError(f"{name}: not a readable signal log ({exc})") from None
    if table.shape[0] == 0:
        raise SignalLogError(f"{name}: the signal log has no sample")
    return dict(zip(NEEDED, table.T))


def frame_count(fps: int, duration: float) -> int:
    """Frames of a playback of ``duration`` s at ``fps``, at least 2."""
    return max(2, int(round(fps * duration)))


def default_duration(runs: Sequence[ArmRun]) -> float:
    """Playback length: the longest run's simulated time, at most :data:`MAX_DURATION`."""
    return min(max(float(r.t[-1]) for r in runs), MAX_DURATION) or 1.0


def arm_frames(runs: Sequence[ArmRun], fps: int = DEFAULT_FPS,
               duration: float | None = None) -> ArmFrames:
    """Sample ``runs`` at ``fps`` over a playback of ``duration`` s (default
    :func:`default_duration`) spanning the longest run; link lengths from the model's
    parameters, the flower from :class:`~scara_cosim.model.FlowerTrajectory`.

    Each frame shows a run's last sample at or before the frame's time, so a run that
    ended early (diverged) holds its last pose.
    """
    if not runs:
        raise ValueError("no run to animate")
    duration = default_duration(runs) if duration is None else duration
    n = frame_count(fps, duration)
    if n > MAX_FRAMES:
        raise ValueError(f"{n} frames ({fps} fps for {duration:g} s) is more than {MAX_FRAMES}")
    t_max = max(float(r.t[-1]) for r in runs)
    times = np.linspace(0.0, t_max, n)
    panels = []
    for r in runs:
        k = np.clip(np.searchsorted(r.t, times, side="right") - 1, 0, len(r.t) - 1)
        panels.append(PanelFrames(r.label, r.q[k], r.torque[k], r.target[k], float(r.t[-1])))
    params = nominal_parameters()
    flower = FlowerTrajectory()
    turn = 2.0 * math.pi / flower.w_turn  # one turn of the polar angle: all five petals
    shape, _, _ = flower.task_space(np.linspace(0.0, turn, _FLOWER_POINTS))
    scale = max(float(np.max(np.abs(p.torque))) for p in panels) or 1.0
    return ArmFrames(times, fps, tuple(panels), float(params.l1), float(params.l2), shape, scale)
