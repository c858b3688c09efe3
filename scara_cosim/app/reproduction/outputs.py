"""The files of one experiment: its CSV signal logs and the paper-like figures (3 to 6)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from scara_cosim.report import Drawer, plot_errors, plot_tracking
from scara_cosim.sim import RunResult
from scara_cosim.study import experiment
from scara_cosim.study.experiments import write_logs

__all__ = ["write_experiment_outputs"]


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
    files[f"fig{fig[0]}"] = out / f"fig{fig[0]}_tracking{suffix}.png"
    files[f"fig{fig[1]}"] = out / f"fig{fig[1]}_errors{suffix}.png"
    drawer.submit(plot_tracking, results, files[f"fig{fig[0]}"],
                  f"Trajectories {what} perturbation", labels)
    drawer.submit(plot_errors, results, files[f"fig{fig[1]}"],
                  f"Position errors {what} perturbation", t_perturb=exp.t_perturb,
                  labels=labels)
    return files
