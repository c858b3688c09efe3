"""sampled.json's content and the report section "Margins and the sample time": predicted limits beside observed ones, and why they differ."""

from __future__ import annotations

import cmath
import math
from collections.abc import Mapping, Sequence

import numpy as np

from scara_cosim.report import Heading, Table, Text
from scara_cosim.study.experiments import TOLERATED_ERROR

from scara_cosim.analysis.sampled.checks import (CEILING_FRACTIONS, DT_FACTORS, FP_FACTORS, LimitChecks, Observation,
                           ObservedLimit, outliving_run)
from scara_cosim.analysis.numbers import as_pair, format_pole
from scara_cosim.analysis.sampled.loops import DT_RANGE, DT_RTOL, SampledResult
from scara_cosim.analysis.poles.tasks import SampledAnalyses

__all__ = ["sampled_entry", "limit_row", "explain", "sampled_blocks"]


def _at_entry(at, times: Sequence[float]) -> dict:
    entry = {"dt": at.dt, "radius": at.radius,
             "margins": None if at.margins is None else at.margins.to_dict()}
    if at.poles is not None:
        entry["poles"] = [[as_pair(z) for z in p] for p in at.poles]
        k = max(range(len(at.poles)), key=lambda i: np.max(np.abs(at.poles[i])))
        z = complex(at.poles[k][int(np.argmax(np.abs(at.poles[k])))])
        entry["slowest"] = {"t": float(times[k]), "z": as_pair(z),
                            "s": as_pair(cmath.log(z) / at.dt)}
    return entry


def _nominal_entry(result: SampledResult) -> dict:
    grid, radii = result.dt_scan
    loop = result.joint_loop
    return {"at": [_at_entry(a, result.times) for a in result.at],
            "dt_limit": result.dt_limit.to_dict(),
            "dt_scan": {"dt": grid.tolist(), "radius": radii.tolist()},
            "joint_loop": None if loop is None else
            {"joint": loop.joint + 1, "t": loop.t, "dt": loop.dt,
             "margins": loop.margins.to_dict()}}


def _sweep_entry(results: Sequence[SampledResult]) -> dict:
    return {"fp": [r.fp for r in results], "radius": [r.at[0].radius for r in results],
            "margins": [{"fp": r.fp, **r.at[0].margins.to_dict()} for r in results
                        if r.at[0].margins is not None]}


def _fmt(value: float | None, digits: int = 4) -> str:
    return "—" if value is None else f"{value:.{digits}g}"


def _below(limit: ObservedLimit, predicted: float | None) -> Observation | None:
    """The smallest run below ``predicted`` (all, when None) that was not tolerated."""
    return min((o for o in limit.runs if not o.tolerated
                and (predicted is None or o.value < predicted)),
               key=lambda o: o.value, default=None)


def _outlived(o: Observation, name: str, dt: float, t_end: float, unit: str,
              frictionless: Observation | None) -> str:
    steps = t_end / dt
    decades = steps * math.log10(o.radius) if o.radius > 0 else -math.inf
    head = (f"at {name} = {o.value:.4g}{unit} the runs still track (largest error "
            f"{o.max_error:.3g} m over the second half), though the sampled loop is unstable "
            f"at {o.unstable_points} of the points (largest |z| {o.radius:.6f}, "
            f"{decades:.1f} decades of growth over the {t_end:g} s run)")
    if o.mean_growth < 0.0:
        return (head + f": averaged over the flower the frozen loops decay at "
                f"{-o.mean_growth:.3g} 1/s (the mean of ln|z|max / dt), so the time-varying "
                "loop loses where it is unstable less than it gains elsewhere")
    if o.surface_over_beta is not None and o.surface_over_beta > 1.0:
        r = o.surface_over_beta
        return (head + f": the reaching law saturates: the median |s| is {r:.3g} beta, where "
                f"its slope is {1.0 / (1.0 + r) ** 2:.2g} of the slope at s = 0 that the "
                "linearisation takes")
    reversals = (f"{o.velocity_reversals} velocity reversals on the busier joint in the second "
                 "half, each one switching the Coulomb friction the linearisation leaves out")
    if frictionless is None:
        return head + f": a nonlinearity the linearisation leaves out bounds it ({reversals})"
    if not frictionless.tolerated:
        return (head + ": without Coulomb friction (fc1 = fc2 = 0 in the plant, and in the "
                f"law's model) the same run fails ({frictionless.why}): friction bounds the "
                f"oscillation ({reversals})")
    return (head + ": it also tracks without Coulomb friction (largest error "
            f"{frictionless.max_error:.3g} m), so what bounds it is not friction but another "
            "nonlinearity of the loop")


def _failed_early(o: Observation, name: str, dt: float, unit: str, t_end: float) -> str:
    tau = o.time_constant(dt)
    folds = 0.5 * t_end / tau
    head = (f"at {name} = {o.value:.4g}{unit} the run fails ({o.why}) while the sampled loop "
            f"is stable (largest |z| {o.radius:.6f})")
    if folds < LIGHTLY_DAMPED_FOLDS:
        return (head + f": its slowest mode decays with a time constant of {tau:.3g} s, by "
                f"{folds:.2g} e-folds over the {0.5 * t_end:g} s the error is judged on: stable, "
                "but too lightly damped for the error bound")
    return (head + f", its slowest mode decaying by {folds:.3g} e-folds over the judged half: "
            "the error comes from what the frozen-time linearisation leaves out (the moving "
            "reference, friction, the model's nonlinearity)")


#: Fewer e-folds of decay than this over the judged half: "too lightly damped".
LIGHTLY_DAMPED_FOLDS = 3.0


def explain(name: str, predicted: float | None, observed: ObservedLimit, dt: float,
            t_end: float, unit: str = "", frictionless: Observation | None = None) -> list[str]:
    """Why the observed limit differs from the predicted one, each reason with its
    number; empty when the prediction lies in the observed bracket.

    ``dt`` is each run's sample time for ``name = "FP"``; for ``name = "dt"`` each run's
    own dt is its value. ``frictionless`` is the :func:`~scara_cosim.analysis.sampled.checks.outliving_run`
    made again without Coulomb friction, when it was.
    """
    reasons = []
    above = outliving_run(observed, predicted)
    if above is not None:
        reasons.append(_outlived(above, name, above.value if name == "dt" else dt, t_end,
                                 unit, frictionless))
    early = _below(observed, predicted)
    if early is not None:
        reasons.append(_failed_early(early, name, early.value if name == "dt" else dt, unit,
                                     t_end))
    return reasons


def limit_row(key: str, analyses: SampledAnalyses, checks: LimitChecks,
              continuous_fp: float | None, search_fp: float | None, run_dt: float) -> dict:
    """One row of the table of predicted against observed limits."""
    dt_pred = analyses.nominal[key].dt_limit
    fp_pred = analyses.fp_limits[key]
    dt_obs, fp_obs = checks.dt[key], checks.fp[key]
    return {"controller": key,
            "dt_predicted": dt_pred.limit, "dt_predicted_stable": dt_pred.stable,
            "dt_tolerated": dt_obs.tolerated, "dt_failed": dt_obs.failed,
            "fp_predicted": fp_pred.limit, "fp_predicted_stable": fp_pred.stable,
            "fp_continuous": continuous_fp,
            "fp_tolerated": fp_obs.tolerated, "fp_failed": fp_obs.failed,
            "fp_search": search_fp,
            "why": explain("dt", dt_pred.limit, dt_obs, run_dt, checks.t_end, " s",
                           checks.without_friction.get(("dt", key)))
            + explain("FP", fp_pred.limit, fp_obs, run_dt, checks.t_end,
                      frictionless=checks.without_friction.get(("fp", key)))}


def sampled_entry(analyses: SampledAnalyses, checks: LimitChecks, dts: Sequence[float],
                  rows: Sequence[dict], ceiling: float) -> dict:
    """sampled.json's content (docs/result-files.md)."""
    return {
        "dts": [float(d) for d in dts],
        "nominal": {k: _nominal_entry(r) for k, r in analyses.nominal.items()},
        "fp_sweep": {k: _sweep_entry(rs) for k, rs in analyses.sweeps.items()},
        "fp_limits": {k: lim.to_dict() for k, lim in analyses.fp_limits.items()},
        "limit_table": list(rows),
        "checks": {k: {"dt": checks.dt[k].to_dict(), "fp": checks.fp[k].to_dict(),
                       "without_friction": {q: o.to_dict() for (q, key), o
                                            in checks.without_friction.items() if key == k}}
                   for k in checks.dt},
        "check_steps": checks.steps,
        "settings": {"dt_range": list(DT_RANGE), "dt_rtol": DT_RTOL,
                     "dt_factors": list(DT_FACTORS), "fp_factors": list(FP_FACTORS),
                     "ceiling_fractions": list(CEILING_FRACTIONS), "check_t_end": checks.t_end,
                     "tolerated_error": TOLERATED_ERROR, "fp_ceiling": ceiling},
    }


def _bracket(tolerated: float | None, failed: float | None, digits: int = 4) -> str:
    if failed is None:
        return f"all tolerated (to {_fmt(tolerated, digits)})"
    if tolerated is None:
        return f"fails at {_fmt(failed, digits)}"
    return f"({_fmt(tolerated, digits)}, {_fmt(failed, digits)}]"


def _limit_cell(limit: float | None, top: str, already: bool = False) -> str:
    """A predicted limit: "stable to" the range's top when there is none, "unstable at ...
    already" when the range's bottom is unstable (``already``)."""
    if limit is None:
        return f"stable to {top}"
    return f"unstable at {limit:.4g} already" if already else f"{limit:.4g}"


def _pole_row(label: str, entry: Mapping, continuous: Mapping | None) -> tuple:
    cells = [label, "—" if continuous is None else
             f"{format_pole(continuous['pole'])} (t = {continuous['t']:.1f} s)"]
    for at in entry["at"]:
        slow = at["slowest"]
        cells.append(f"{math.hypot(*slow['z']):.6f}, s = {format_pole(slow['s'])} "
                     f"(t = {slow['t']:.1f} s)")
    return tuple(cells)


def _margin_row(label: str, entry: Mapping) -> tuple:
    m = entry["at"][0]["margins"]
    gains = ", ".join(_fmt(g) for g in m["gain"])
    phases = ", ".join(_fmt(p) for p in m["phase"])
    return (label, gains, phases, f"{m['disk']:.4g}",
            f"±{m['disk_gain_db']:.3g} dB, ±{m['disk_phase_deg']:.3g}°", f"{m['t_disk']:.1f}")


def sampled_blocks(data: Mapping, labels: Mapping[str, str] | None = None,
                   continuous: Mapping | None = None) -> list:
    """The section "Margins and the sample time" as document blocks, from sampled.json
    (and, for the continuous slowest poles beside the sampled ones, poles.json's
    ``nominal``)."""
    labels, continuous = labels or {}, continuous or {}
    if not data["limit_table"]:  # every controller left out (the section above says why)
        return [Heading("Margins and the sample time"),
                Text("No controller of this study is in the linear analysis, so no sampled "
                     "loop was analysed or checked.")]
    run_dt = data["dts"][0]
    ceiling = data["settings"]["fp_ceiling"]
    top = f"{data['settings']['dt_range'][1]:g} s"
    limits = tuple(
        (labels.get(r["controller"], r["controller"]),
         _limit_cell(r["dt_predicted"], top, r["dt_predicted_stable"] is None),
         _bracket(r["dt_tolerated"], r["dt_failed"]),
         _limit_cell(r["fp_predicted"], f"the ceiling {ceiling:.2f}",
                     r["fp_predicted_stable"] is None),
         _limit_cell(r["fp_continuous"], "the ceiling"),
         _bracket(r["fp_tolerated"], r["fp_failed"], 5),
         _fmt(r["fp_search"], 5)) for r in data["limit_table"])
    margins = tuple(_margin_row(labels.get(k, k), e) for k, e in data["nominal"].items())
    poles = tuple(_pole_row(labels.get(k, k), e, continuous.get(k, {}).get("slowest"))
                  for k, e in data["nominal"].items())
    why = [Text(f"**{labels.get(r['controller'], r['controller'])}**: " + "; ".join(r["why"])
                + ".") for r in data["limit_table"] if r["why"]]
    why += [Text(f"Failed: {labels.get(k, k)}: {reason}; left out of this section.")
            for k, reason in data.get("failed", {}).items()]
    return [
        Heading("Margins and the sample time"),
        Text("The master holds each torque over the step (zero-order hold) and steps the "
             "SMCD's integral by forward Euler. At every frozen point the plant block and the "
             "law block are linearised apart (`control.linearize`), the plant discretised with "
             "ZOH (`control.sample_system`) and closed with the law as the master steps it: "
             "the sampled loop. Its poles z tend to exp(s dt) of the continuous poles as dt "
             "goes to 0. The dt limit is the largest dt at which |z| < 1 at every point, from a "
             f"log scan over [{data['settings']['dt_range'][0]:g}, {top}] and bisection to "
             f"{data['settings']['dt_rtol']:g} relative. Margins break the loop at the plant "
             "input (the torques): gain and phase margins per joint with the other joint's "
             "loop closed, and the multi-loop disk margin (`control.disk_margins`, skew 0), "
             f"at the run's dt = {run_dt:g} s, the worst over the points."),
        Table(("controller", "continuous: slowest pole",
               *(f"sampled at {dt:g} s: largest |z|, its ln(z)/dt" for dt in data["dts"])),
              poles),
        Table(("controller", "gain margin (joint 1, 2)", "phase margin, deg (1, 2)",
               "disk margin", "it guarantees", "at t (s)"), margins),
        Heading("Predicted and observed limits", 3),
        Text("Predicted: the sampled loop's dt limit (nominal plant) and its FP limit at "
             f"dt = {run_dt:g} s, beside the continuous loop's. Observed: experiment 1's runs "
             f"({data['settings']['check_t_end']:g} s) at dt = the predicted limit times "
             f"{', '.join(f'{f:g}' for f in data['settings']['dt_factors'])}, and at FP "
             "(acting from t = 0, as in the analysis) = the predicted FP limit times "
             f"{', '.join(f'{f:g}' for f in data['settings']['fp_factors'])}, or the ceiling "
             f"times {', '.join(f'{f:g}' for f in data['settings']['ceiling_fractions'])} "
             "when it is predicted stable to the ceiling. A run is tolerated when it completes "
             f"with the error norm below {data['settings']['tolerated_error']:g} m over its "
             "second half (the sweeps' rule); "
             "(a, b] is the largest tolerated and the smallest failed value. The FP search is "
             "experiment 2's (FP from mid-run)."),
        Table(("controller", "dt limit, predicted (s)", "dt, observed (s)",
               "FP limit, sampled", "FP limit, continuous", "FP, observed", "FP search"),
              limits),
        *why,
    ]
