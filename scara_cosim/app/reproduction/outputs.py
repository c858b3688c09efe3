"""The files of one experiment: its CSV signal logs and the paper-like figures (3 to 6)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from scara_cosim.report import Drawer, plot_errors, plot_tracking
from scara_cosim.sim import RunResult
from scara_cosim.study import PAPER_CONTROLLERS, experiment
from scara_cosim.study.experiments import write_logs
from scara_cosim.study.specs import short_label

__all__ = ["ANIMATION_FILE", "write_experiment_outputs"]

#: Experiment 1's animation of the paper's laws, the one the report embeds.
ANIMATION_FILE = "arm_animation.html"


def write_experiment_outputs(number: int, results: Mapping[str, RunResult], out: Path,
                             quick: bool, labels: Mapping[str, str] | None = None,
                             drawer: Drawer | None = None) -> dict:
    """CSV logs and the paper-like figures of one experiment; returns name to path.

    The logs are written before returning; the figures by ``drawer`` (here when omitted).
    """
    drawer = drawer or Drawer(background=False)
    exp = experiment(number, quick)
    files = {f"csv_{number}_{k}": p for k, p in
             zip(results, write_logs(results, out, f"experiment{number}"))}
    fig = (3, 4) if number == 1 else (5, 6)
    suffix = "" if number == 1 else "_perturbed"
    what = "without" if number == 1 else "with"
    if number == 1 and (page := _write_animation(results, out / ANIMATION_FILE,
                                                 labels or {})) is not None:
        files["animation"] = page
    files[f"fig{fig[0]}"] = out / f"fig{fig[0]}_tracking{suffix}.png"
    files[f"fig{fig[1]}"] = out / f"fig{fig[1]}_errors{suffix}.png"
    drawer.submit(plot_tracking, results, files[f"fig{fig[0]}"],
                  f"Trajectories {what} perturbation", labels)
    drawer.submit(plot_errors, results, files[f"fig{fig[1]}"],
                  f"Position errors {what} perturbation", t_perturb=exp.t_perturb,
                  labels=labels)
    return files


def _write_animation(results: Mapping[str, RunResult], path: Path,
                     labels: Mapping[str, str]) -> Path | None:
    """The arm of the paper's laws side by side (of every run when none of them ran), from
    the runs' own logs: no run is added, and the page is written in a fraction of a second.
    None, and no file, when no run logged a sample."""
    from scara_cosim.report.animation import write_arm_animation
    from scara_cosim.report.arm_frames import ArmRun, arm_frames

    keys = [k for k in results if k in PAPER_CONTROLLERS] or list(results)
    runs = [ArmRun.from_signals(short_label(labels.get(k, k)), results[k].log.column)
            for k in keys if len(results[k].log)]
    if not runs:  # every run failed before its first sample: nothing moves
        return None
    names = ", ".join(r.label for r in runs)
    return write_arm_animation(
        arm_frames(runs), path, f"Experiment 1: {names}",
        f"Experiment 1 played back: {names}, each arm with the reference flower (dashed), "
        "the point it should be at (red), its path so far (blue) and its joint torques "
        "(bars on one log scale for all).")
