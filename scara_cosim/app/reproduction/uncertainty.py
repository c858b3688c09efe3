"""The reproduction's study beyond the paper: the shipped uncertainty sweep, run on the shared engine."""

from __future__ import annotations

import dataclasses
import math
import shutil
from collections.abc import Sequence
from pathlib import Path

from scara_cosim.control import is_fmu_path, is_import_path
from scara_cosim.report import Drawer
from scara_cosim.report.sweep_figures import plot_ise_ecdf, plot_success
from scara_cosim.study import ControllerSpec
from scara_cosim.study.context import RunContext
from scara_cosim.sweep import STUDIES_DIR, SweepSpec, load_spec, read_runs, run_sweep
from scara_cosim.sweep.runner import SPEC_COPY
from scara_cosim.sweep.store import MANIFEST
from scara_cosim.sweep.summary import COMPLETED

__all__ = ["UNCERTAINTY_SPEC", "UNCERTAINTY_DIR", "UncertaintyStudy", "uncertainty_spec",
           "run_uncertainty", "draw_uncertainty"]

#: The shipped spec (docs/sweep.md): +-20 % on the inertia and friction coefficients,
#: sensor noise and saturation, for the paper's four controllers and the designed SMCD.
UNCERTAINTY_SPEC = STUDIES_DIR / "uncertainty.toml"
#: Sub-folder of the reproduction's output that holds the sweep (docs/result-files.md).
UNCERTAINTY_DIR = "uncertainty"


@dataclasses.dataclass(frozen=True)
class UncertaintyStudy:
    """What the uncertainty phase computed, for the report.

    Attributes
    ----------
    summary : dict
        ``uncertainty/summary.json``.
    spec : dict
        The canonical spec that ran (``SweepSpec.canonical``).
    steps : int
        Co-simulation steps of all its runs.
    wall_time : float
        Seconds the phase took.
    files : dict
        Name to path of what it wrote.
    """

    summary: dict
    spec: dict
    steps: int
    wall_time: float
    files: dict


def uncertainty_spec(specs: Sequence[ControllerSpec], quick: bool,
                     path: Path = UNCERTAINTY_SPEC) -> SweepSpec | None:
    """The shipped spec restricted to the reproduction's controllers and their gains,
    with the controllers of the user's own after them.

    The spec's controllers that the reproduction runs are kept, in the spec's order; then
    each controller the user gave that is not the study's own (an import path or a
    controller FMU), in the reproduction's order: the study beyond the paper compares
    them too. Gains the reproduction changed (``--gain``) are the sweep's fixed gains of
    that key. None when no controller is left. A spec changed this way no longer matches
    the file's text, so it keeps none (the sweep then writes no ``spec.toml``).
    """
    spec = load_spec(path, quick)
    chosen = {s.key: s for s in specs}
    # a key the sweep resolves by itself: the spec's own, or one that names its controller
    own = tuple(k for k in chosen if k not in spec.controllers
                and (is_import_path(k) or is_fmu_path(k)))
    keys = tuple(k for k in spec.controllers if k in chosen) + own
    if not keys:
        return None
    fixed = {k: dict(v) for k, v in spec.gains if k in keys}
    changed = False
    for key in keys:
        base = dict(spec.controller_spec(key).gains)
        for name, value in chosen[key].gains:
            if base.get(name) != value:
                fixed.setdefault(key, {})[name] = value
                changed = True
    if keys == spec.controllers and not changed:
        return spec
    gains = tuple((k, tuple(fixed[k].items())) for k in keys if k in fixed)
    return dataclasses.replace(spec, controllers=keys, gains=gains, source="")


def _clear(folder: Path) -> None:
    """Remove the sweep an earlier ``reproduce`` left in ``folder`` (it is recomputed)."""
    if not (folder / MANIFEST).exists():
        return
    shutil.rmtree(folder / "runs", ignore_errors=True)
    for name in (MANIFEST, SPEC_COPY, "summary.json"):
        (folder / name).unlink(missing_ok=True)


def _steps(out: Path, spec: SweepSpec) -> int:
    """Steps simulated: a completed run's whole length, a diverged run's up to its stop."""
    frame = read_runs(out)
    dts = frame["dt"] if "dt" in frame else [spec.dts[0]] * len(frame)
    total = 0
    for status, t_fail, dt in zip(frame["status"], frame["t_fail"], dts):
        if status in COMPLETED:  # an off-track run's t_fail is when it left the bound
            total += int(round(spec.t_end / dt))
        elif status in ("diverged", "error") and math.isfinite(t_fail):
            total += int(round(t_fail / dt))
    return total


def run_uncertainty(run: RunContext, out: Path, specs: Sequence[ControllerSpec], quick: bool,
                    quiet: bool = False) -> UncertaintyStudy | None:
    """Run the uncertainty sweep into ``out/uncertainty`` on ``run``'s engine, FMU and
    stepper (no figures: see :func:`draw_uncertainty`).

    The summary labels a controller as the reproduction does (a changed gain is named).
    None when no controller of the spec is among ``specs``.
    """
    spec = uncertainty_spec(specs, quick)
    if spec is None:
        return None
    folder = Path(out) / UNCERTAINTY_DIR
    _clear(folder)
    outcome = run_sweep(spec, folder, engine=run.engine, quiet=quiet, fmu=run.fmu,
                        stepper=run.stepper)
    return UncertaintyStudy(summary=outcome.summary, spec=spec.canonical(),
                            steps=_steps(folder, spec), wall_time=outcome.wall_time,
                            files={"uncertainty": folder})


def draw_uncertainty(study: UncertaintyStudy, out: Path, drawer: Drawer) -> dict[str, Path]:
    """The study's two figures in ``out``, drawn by ``drawer``; returns name to path."""
    files = {"uncertainty_success": Path(out) / "uncertainty_success.png",
             "uncertainty_ecdf": Path(out) / "uncertainty_ise_ecdf.png"}
    drawer.submit(plot_success, study.summary, files["uncertainty_success"])
    drawer.submit(plot_ise_ecdf, study.summary, files["uncertainty_ecdf"])
    return files
