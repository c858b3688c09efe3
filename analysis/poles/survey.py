"""The whole analysis: the pole analysis run, then poles.json, its figures, the sampled analysis and analysis.md written."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from scara_cosim.control import is_fmu_path
from scara_cosim.fmi import resolve_fmu
from scara_cosim.fmi.controller_probe import probe_capabilities
from scara_cosim.model import fp_ceiling
from scara_cosim.report import Drawer, Heading, Table, Text, to_markdown
from scara_cosim.sim import DEFAULT_DT
from scara_cosim.sim.result_file import write_json
from scara_cosim.study import as_spec, study_specs
from scara_cosim.study.paper import PAPER_FP_TOLERATED

from scara_cosim.analysis.poles import figures as pole_figures
from scara_cosim.analysis.linear.fp_stability import FpRow, StabilityLimit, fp_table, time_domain_limits
from scara_cosim.analysis.linear.linearisation import ANALYSED_CONTROLLERS, ControllerPoles, linearisation_points
from scara_cosim.analysis.numbers import as_pair, format_pole, format_roots
from scara_cosim.analysis.sampled.section import sampled_blocks
from scara_cosim.analysis.sampled.survey import run_sampled_analysis, write_sampled_files
from scara_cosim.analysis.settings import analysis_sizes
from scara_cosim.analysis.linear.surface import analyse_surface, surface_gains
from scara_cosim.analysis.poles.tasks import LoopAnalyses, TaskMapper, analyse_loops, in_place

__all__ = ["NOT_ANALYSED_FMU", "not_analysed_reason", "run_analysis", "read_fp_limits", "PoleAnalysis",
           "run_pole_analysis", "write_pole_files", "write_analysis_markdown", "analysis_blocks"]


def read_fp_limits(out_dir: Path, robustness: Mapping | None = None
                   ) -> dict[str, float | None] | None:
    """The time-domain FP limits the FP table shows: of ``robustness`` (FP search results
    or their dicts, by controller) when given, else of ``out_dir/robustness.json`` (its
    entries by controller, as the robustness command and reproduce write it) when that
    exists; None without either
    (:func:`~scara_cosim.analysis.linear.fp_stability.time_domain_limits`).
    """
    if robustness is None:
        path = out_dir / "robustness.json"
        if not path.exists():
            return None
        data = json.loads(path.read_text(encoding="utf-8"))
        robustness = ({k: v for k, v in data.items() if isinstance(v, dict)}
                      if isinstance(data, dict) else None)
    return time_domain_limits(robustness)


def _plot(out: Path, nominal: Mapping, sweeps: Mapping, limits: Mapping,
          drawer: Drawer) -> dict[str, Path]:
    if not nominal:  # every controller left out: no poles to draw
        return {}
    files = {"pole_map": out / "pole_map.png", "pole_migration": out / "pole_migration.png",
             "max_real_vs_fp": out / "max_real_vs_fp.png"}
    drawer.submit(pole_figures.plot_pole_maps, nominal, files["pole_map"])
    drawer.submit(pole_figures.plot_pole_migration, sweeps, files["pole_migration"])
    drawer.submit(pole_figures.plot_max_real_vs_fp, sweeps, limits, files["max_real_vs_fp"])
    return files


def _differencing(results: Sequence[ControllerPoles]) -> dict:
    """The finite-difference settings the poles were computed with, read from the poles
    (None when no loop was analysed: no poles, no settings to report)."""
    used = {(cp.eps, cp.richardson) for cp in results}
    if not used:
        return {"eps": None, "richardson": None}
    if len(used) != 1:
        raise ValueError(f"the poles mix finite-difference settings {sorted(used)}")
    eps, richardson = used.pop()
    return {"eps": eps, "richardson": richardson}


def _nominal_entry(cp: ControllerPoles) -> dict:
    """poles.json's entry of one loop's frozen-time poles on the nominal plant."""
    return {"fp": cp.fp,
            "poles": [[as_pair(z) for z in p.poles] for p in cp.points],
            "damping": [p.damping.tolist() for p in cp.points],
            "wn": [p.wn.tolist() for p in cp.points],
            "max_real": cp.max_real,
            "slowest": {"t": cp.slowest[0], "pole": as_pair(cp.slowest[1])},
            "least_damped": {"t": cp.least_damped[0], "pole": as_pair(cp.least_damped[1]),
                             "damping": cp.least_damped[2]}}


def _fp_table_entry(r: FpRow, limit: StabilityLimit) -> dict:
    """poles.json's row of the FP table."""
    return {"controller": r.controller, "linear_limit": r.linear_limit,
            "linear_stable_to_ceiling": r.linear_stable_to_ceiling,
            "linear_tol": r.linear_tol, "linear_fp_stable": limit.fp_stable,
            "time_domain": r.time_domain, "paper": r.paper, "ceiling": r.ceiling,
            "time_domain_searched": r.time_domain_searched}


def run_analysis(out_dir: str | Path, quick: bool = False,
                 controllers: Sequence = ANALYSED_CONTROLLERS,
                 robustness: Mapping | None = None, *, fmu: str | Path | None = None,
                 mapper: TaskMapper | None = None, drawer: Drawer | None = None,
                 dts: Sequence[float] = (DEFAULT_DT,), stepper: str = "auto") -> dict:
    """Run the pole analysis (surface, poles, FP sweep) and the sampled analysis, and write
    their files: poles.json, sampled.json, the PNGs and analysis.md.

    Parameters
    ----------
    out_dir : str or Path
        Output folder (created).
    quick : bool
        The quick sizes of :data:`scara_cosim.analysis.settings.QUICK_SIZES` (fewer points, FP
        values, a wider bisection bracket).
    controllers : sequence of str or ControllerSpec
        Registry names (the paper's gains) or specs of variants; results by name or key.
    robustness : mapping, optional
        Time-domain FP search results by controller (``FpSearchResult`` or its dict);
        when omitted, ``out_dir/robustness.json`` is read if it exists (:func:`read_fp_limits`).
    fmu : str or Path, optional
        The FMU file (:func:`scara_cosim.fmi.build.fmu_path` when omitted).
    mapper : TaskMapper, optional
        Where the loops' tasks run (:mod:`scara_cosim.analysis.poles.tasks`); here, in order, when omitted.
        The results do not depend on it.
    drawer : Drawer, optional
        Draws the figures (:class:`scara_cosim.report.drawing.Drawer`); here, before
        returning, when omitted.
    dts : sequence of float
        Sample times of the sampled loops (:mod:`scara_cosim.analysis.sampled.survey`); the first is
        the run's: the margins against FP, the FP limit and the checks use it.
    stepper : str
        Which step engine makes the steps of the checks' runs (:data:`scara_cosim.sim.steppers.STEPPERS`).

    Returns
    -------
    dict
        The content of poles.json, plus ``"sampled"``: sampled.json's, and ``"files"``:
        the paths written (the figures' once ``drawer`` has drawn them).
    """
    dts = _sample_times(dts)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fmu = str(resolve_fmu(fmu))
    mapper = mapper or in_place(fmu)
    drawer = drawer or Drawer(background=False)
    searched = read_fp_limits(out, robustness)
    poles = run_pole_analysis(controllers, quick, searched, mapper)
    data, files = write_pole_files(out, poles, drawer)  # kept should the sampled part fail
    continuous = {k: lim.fp_limit for k, lim in poles.loops.limits.items()}
    sampled = run_sampled_analysis(
        poles.specs, poles.points, poles.fps, quick=quick, dts=dts, tol=poles.settings["tol"],
        ceiling=poles.ceiling, continuous=continuous, searched=searched, mapper=mapper,
        stepper=stepper)
    data["sampled"] = sampled.data
    files.update(write_sampled_files(out, sampled, drawer))
    files["markdown"] = write_analysis_markdown(out, data)
    data["files"] = {k: str(v) for k, v in files.items()}
    return data


@dataclasses.dataclass(frozen=True)
class PoleAnalysis:
    """What the pole analysis found, before any file is written.

    ``specs`` are the loops analysed (a controller FMU left out, a failed loop dropped),
    ``not_analysed`` why each FMU was left out, ``settings`` the sizes used.
    """

    points: Sequence
    fps: np.ndarray
    ceiling: float
    settings: dict
    specs: tuple
    not_analysed: dict
    loops: LoopAnalyses
    table: list


def run_pole_analysis(controllers: Sequence, quick: bool,
                      searched: Mapping[str, float | None] | None,
                      mapper: TaskMapper) -> PoleAnalysis:
    """Every loop's frozen-time poles on the flower, its poles against FP and its linear
    FP limit, on ``mapper``; ``searched`` are the time-domain limits the table adds."""
    size = dict(analysis_sizes(quick))
    points = linearisation_points(size["n_points"])
    specs = [as_spec(c) for c in controllers]
    # a controller FMU is linearised from the outside, which needs a saved state
    not_analysed = {s.key: why for s in specs if (why := not_analysed_reason(s))}
    specs = [s for s in specs if s.key not in not_analysed]
    ceiling = fp_ceiling()
    fps = np.linspace(1.0, ceiling - 0.01, size["n_fp"])
    loops = analyse_loops(specs, points, fps, size["tol"], mapper)
    specs = [s for s in specs if s.key not in loops.failed]  # the others go on
    table = fp_table(loops.limits, searched, {s.key: PAPER_FP_TOLERATED.get(s.controller)
                                              if s.paper else None for s in specs})
    return PoleAnalysis(points, fps, ceiling, {"quick": bool(quick), **size}, tuple(specs),
                        not_analysed, loops, table)


def write_pole_files(out: Path, poles: PoleAnalysis,
                     drawer: Drawer) -> tuple[dict, dict[str, Path]]:
    """poles.json and the pole figures in ``out``; poles.json's content and the files."""
    files = _plot(out, poles.loops.nominal, poles.loops.sweeps, poles.loops.limits, drawer)
    data = _poles_content(poles.points, poles.ceiling, poles.loops, poles.table,
                          poles.not_analysed, poles.settings)
    files["poles"] = write_json(out / "poles.json", data)
    return data, files


def write_analysis_markdown(out: Path, data: Mapping) -> Path:
    """analysis.md: the pole and the sampled sections (no figures) of ``data``."""
    path = out / "analysis.md"
    path.write_text(to_markdown(analysis_blocks(data)
                                + sampled_blocks(data["sampled"], None, data["nominal"])),
                    encoding="utf-8")
    return path


def _poles_content(points, ceiling: float, loops, table, not_analysed: Mapping,
                   settings: Mapping) -> dict:
    """poles.json's content (docs/result-files.md)."""
    nominal, sweeps, limits = loops.nominal, loops.sweeps, loops.limits
    return {
        "surface": _surfaces(),
        "points_t": [p.t for p in points],
        "fp_ceiling": ceiling,
        "nominal": {n: _nominal_entry(cp) for n, cp in nominal.items()},
        "fp_sweep": {n: {"fp": list(sw.fps), "max_real": sw.max_real.tolist()}
                     for n, sw in sweeps.items()},
        "fp_table": [_fp_table_entry(r, limits[r.controller]) for r in table],
        "not_analysed": dict(not_analysed),
        "failed": dict(loops.failed),
        "settings": {**settings,
                     **_differencing([*nominal.values(), *(cp for sw in sweeps.values()
                                                           for cp in sw.poles)])},
    }


def _surfaces() -> dict:
    """poles.json's ``surface``: the SMCD surface with the paper's and the designed gains."""
    paper, designed = (s.build() for s in study_specs(["smcd", "smcd-designed"]))
    return {"paper": analyse_surface(**surface_gains(paper)).to_dict(),
            "designed": analyse_surface(**surface_gains(designed)).to_dict()}


def _sample_times(dts: Sequence[float]) -> tuple[float, ...]:
    """The sample times as floats; each finite and > 0, at least one."""
    found = tuple(float(d) for d in dts)
    bad = [d for d in found if not (math.isfinite(d) and d > 0.0)]
    if not found or bad:
        raise ValueError(f"sample times {list(dts)!r} must be one or more finite values > 0")
    return found


#: Why the linear analysis leaves a controller FMU out, ``{missing}`` naming what it lacks.
NOT_ANALYSED_FMU = ("a controller FMU with {missing}; the analysis linearises a controller "
                    "FMU from the outside, from a saved state of it")


def not_analysed_reason(spec) -> str:
    """Why the analysis leaves the controller of ``spec`` out, "" when it analyses it: a
    controller FMU whose states over a step cannot be probed
    (:class:`~scara_cosim.fmi.controller_probe.ProbeCapabilities`)."""
    if not is_fmu_path(spec.controller):
        return ""
    missing = probe_capabilities(spec.description).missing
    return NOT_ANALYSED_FMU.format(missing=missing) if missing else ""


def _surface_row(name: str, d: Mapping) -> tuple:
    return (name, f"{d['lp']:.4g}", f"{d['li']:.4g}", f"{d['ld']:.4g}", f"{d['lp'] ** 2:.4g}",
            f"{4 * d['ld'] * d['li']:.4g}", "met" if d["condition_met"] else "**not met**",
            format_roots(d["roots"]), f"{d['zeta']:.4g}", f"{d['omega_n']:.4g}")


def _limit_text(row: Mapping) -> str:
    if row["linear_stable_to_ceiling"]:
        return "stable to the ceiling"
    return f"{row['linear_limit']:.2f} (stable at {row['linear_fp_stable']:.2f})"


def _time_domain_text(row: Mapping) -> str:
    if row["time_domain"] is not None:
        return f"{row['time_domain']:.2f}"
    return "none (fails at FP = 1)" if row.get("time_domain_searched") else "not run"


def analysis_blocks(data: Mapping, labels: Mapping[str, str] | None = None) -> list:
    """The analysis section (no figures) as document blocks, from poles.json's content.

    ``analysis.md`` and the reproduction report both render these blocks.
    """
    labels = labels or {}
    if not data["nominal"]:
        return _nothing_analysed(data, labels)
    paper, designed = data["surface"]["paper"], data["surface"]["designed"]
    verdict = "meet" if paper["condition_met"] else "do **not** meet"
    poles = tuple(
        (labels.get(k, k), f"{d['max_real']:.4g}",
         f"{format_pole(d['slowest']['pole'])} (t = {d['slowest']['t']:.1f} s)",
         f"{format_pole(d['least_damped']['pole'])} (t = {d['least_damped']['t']:.1f} s)",
         f"{d['least_damped']['damping']:.4g}") for k, d in data["nominal"].items())
    limits = tuple(
        (labels.get(r["controller"], r["controller"]), _limit_text(r),
         _time_domain_text(r),
         "—" if r["paper"] is None else f"{r['paper']:g}") for r in data["fp_table"])
    settings = data["settings"]
    return [
        Heading("Linear analysis: sliding surface and frozen-time poles"),
        Heading("The SMCD sliding surface (paper eq. 18)", 3),
        Text("On the sliding surface the joint error obeys ld e'' + lp e' + li e = 0; the "
             f"paper asks for lp^2 > 4 ld li (distinct real roots). The paper's gains {verdict} "
             f"that condition: on the surface the error oscillates at {paper['omega_n']:.4g} "
             f"rad/s with damping {paper['zeta']:.3g} and a {paper['decay_time_constant']:.3g} s "
             "decay. The designed surface keeps ld and omega_n and sets zeta = "
             f"{designed['zeta']:.3g} (`scara_cosim.control.design_surface`)."),
        Table(("surface", "lp", "li", "ld", "lp^2", "4 ld li", "condition", "roots", "zeta",
               "omega_n (rad/s)"),
              (_surface_row("paper (lp, li, ld printed)", paper),
               _surface_row(f"designed (zeta = {designed['zeta']:.3g})", designed))),
        Heading("Frozen-time poles on the flower (nominal plant)", 3),
        Text("Each loop (the FMU through model exchange as a `control.nlsys` block, the "
             "co-simulation's own controller objects as the other block, joined by "
             f"`control.interconnect`) is linearised with `control.linearize` at "
             f"{len(data['points_t'])} points of the flower, with the state on the reference "
             "(integral states 0, so s = 0) and the reference row as input. The points are "
             "not equilibria: the eigenvalues of A there are frozen-time poles. Coulomb "
             "friction is constant in a sliding mode and drops out of A; samples where a "
             "reference joint velocity is near 0 (stiction, no linearisation) are shifted."),
        Table(("controller", "max Re", "slowest pole (t)", "least damped pole (t)",
               "its damping"), poles),
        Text("With the exact model the inverse-dynamics loop has the poles of s^2 + Kv s + Kp, "
             "and the joint-space SMCD the two surface roots plus the reaching-law pole "
             "-delta/beta per joint, at every point. The task-space SMCD's error dynamics are "
             "the same in Cartesian coordinates, but that change of coordinates depends on "
             "time, so its frozen-time poles in joint coordinates differ."),
        Heading("Linear stability limit in FP", 3),
        Text(f"Plant FP set from t = 0, controllers nominal: the smallest FP at which some "
             f"pole reaches Re >= 0 at some point, by a {settings['n_fp']}-value scan and "
             f"bisection to a bracket of width <= {settings['tol']} on [1, "
             f"{data['fp_ceiling']:.2f}] (the ceiling where M stops being positive definite). "
             "A frozen-time pole in the right half plane is a local, linear statement: the "
             "time-domain criterion may still tolerate the FP, since the saturating reaching "
             "law and the moving reference are outside the linearisation."),
        Table(("controller", "linear limit", "time-domain largest tolerated", "paper"), limits),
        *_left_out(data, labels),
    ]


def _left_out(data: Mapping, labels: Mapping[str, str]) -> list:
    return ([Text(f"Not analysed: {labels.get(k, k)}: {why}.")
             for k, why in data.get("not_analysed", {}).items()]
            + [Text(f"Failed: {labels.get(k, k)}: its analysis failed ({why}); the other "
                    "controllers' analyses are complete.")
               for k, why in data.get("failed", {}).items()])


def _nothing_analysed(data: Mapping, labels: Mapping[str, str]) -> list:
    """The section when the study's controllers were all left out: what and why, no tables."""
    return [Heading("Linear analysis: sliding surface and frozen-time poles"),
            Text("The linear analysis left out every controller of this study, so it has no "
                 "poles, FP limits or figures to show:"),
            *_left_out(data, labels)]
