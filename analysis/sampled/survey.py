"""The sampled-data analysis and its checks by co-simulation, then sampled.json and its figures written apart."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from scara_cosim.report import Drawer
from scara_cosim.sim.result_file import write_json
from scara_cosim.study import ControllerSpec, experiment

from scara_cosim.analysis.sampled import figures as sampled_figures
from scara_cosim.analysis.sampled.checks import check_limits
from scara_cosim.analysis.linear.linearisation import LinearisationPoint
from scara_cosim.analysis.sampled.section import limit_row, sampled_entry
from scara_cosim.analysis.poles.tasks import SampledAnalyses, TaskMapper, analyse_sampled_loops

__all__ = ["MARGIN_FP_COUNT", "margin_fps", "SampledSurvey", "run_sampled_analysis",
           "write_sampled_files"]

#: FP values (of the FP sweep's grid, its ends included) at which the margins are
#: computed, full and quick: each costs about 30 ms a point and loop.
MARGIN_FP_COUNT = {False: 4, True: 2}


def margin_fps(fps: Sequence[float], count: int) -> tuple[float, ...]:
    """``count`` values of the FP grid, spread evenly over it, both ends included."""
    index = np.unique(np.round(np.linspace(0, len(fps) - 1, min(count, len(fps)))).astype(int))
    return tuple(float(fps[i]) for i in index)


def _figures(out: Path, analyses, run_dt: float, drawer: Drawer) -> dict[str, Path]:
    files = {"sampled_radius_vs_dt": out / "sampled_radius_vs_dt.png",
             "margins_vs_fp": out / "margins_vs_fp.png",
             "joint_loop": out / "joint_loop.png"}
    drawer.submit(sampled_figures.plot_radius_vs_dt, analyses.nominal, run_dt,
                  files["sampled_radius_vs_dt"])
    drawer.submit(sampled_figures.plot_margins_vs_fp, analyses.sweeps, files["margins_vs_fp"])
    drawer.submit(sampled_figures.plot_joint_loop, analyses.nominal, files["joint_loop"])
    return files


@dataclasses.dataclass(frozen=True)
class SampledSurvey:
    """What the sampled analysis found: sampled.json's content and the analyses its
    figures draw (``drawn``: some loop is left to draw)."""

    data: dict
    analyses: SampledAnalyses
    run_dt: float
    drawn: bool


def run_sampled_analysis(specs: Sequence[ControllerSpec],
                         points: Sequence[LinearisationPoint], fps: Sequence[float], *,
                         quick: bool, dts: Sequence[float], tol: float, ceiling: float,
                         continuous: Mapping[str, float | None],
                         searched: Mapping[str, float | None] | None, mapper: TaskMapper,
                         stepper: str = "auto") -> SampledSurvey:
    """The sampled loops of ``specs`` at ``dts`` (the first is the run's), their limits
    checked by runs on ``mapper``; nothing is written.

    ``continuous`` maps keys to the continuous loop's FP limit and ``searched`` to the FP
    search's tolerated FP, for the table.
    """
    analyses = analyse_sampled_loops(specs, points, fps,
                                     margin_fps(fps, MARGIN_FP_COUNT[bool(quick)]), dts, tol,
                                     mapper)
    specs = [s for s in specs if s.key not in analyses.failed]
    checks = check_limits(specs, points, analyses.nominal, analyses.fp_limits, dts[0], ceiling,
                          experiment(1, quick).t_end, mapper, stepper)
    specs = [s for s in specs if s.key not in checks.failed]
    searched = searched or {}
    rows = [limit_row(s.key, analyses, checks, continuous.get(s.key), searched.get(s.key),
                      dts[0]) for s in specs]
    data = sampled_entry(analyses, checks, dts, rows, ceiling)
    data["failed"] = {**analyses.failed, **checks.failed}
    data["settings"].update({"quick": bool(quick), "n_margin_fp": MARGIN_FP_COUNT[bool(quick)]})
    return SampledSurvey(data, analyses, dts[0], bool(specs))


def write_sampled_files(out: Path, survey: SampledSurvey, drawer: Drawer) -> dict[str, Path]:
    """sampled.json and, when some loop is left to draw, its figures, in ``out``."""
    files = _figures(out, survey.analyses, survey.run_dt, drawer) if survey.drawn else {}
    files["sampled"] = write_json(out / "sampled.json", survey.data)
    return files
