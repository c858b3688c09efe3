"""What the reproduction report shows, as JSON data taken from one reproduction (kept beside docs/results.md)."""

from __future__ import annotations

import datetime
import json
import subprocess
from collections.abc import Mapping
from pathlib import Path

from scara_cosim.sim import RunResult
from scara_cosim.study import FpSearchResult

from scara_cosim.app.report_page.formatting import max_error_after
from scara_cosim.app.reproduction.results import StudyResults

__all__ = ["REPORT_FIGURES", "collect_report_data"]

#: The figures (and the animation) the report shows, by their key in :attr:`StudyResults.files`.
REPORT_FIGURES = ("fig3", "fig4", "fig5", "fig6", "fp_search", "analysis_max_real_vs_fp",
                  "analysis_pole_map", "analysis_pole_migration",
                  "analysis_sampled_radius_vs_dt", "analysis_margins_vs_fp",
                  "analysis_joint_loop", "forensics_residuals", "animation")
#: What of a hypothesis the report does not show (forensics.json keeps it all).
_FORENSIC_DETAIL = ("starts", "round_number_checks", "fixed", "bounds", "reason")


def _commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, timeout=5, cwd=Path(__file__).parent)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _run(res: RunResult) -> dict:
    """The numbers of one run the report shows."""
    d = res.to_dict()
    return {"status": d["status"], "t_end": d["t_end"], "dt": d["dt"], "fp": d["fp"],
            "t_perturb": d["t_perturb"], "t_fail": d.get("t_fail"), "ise": d["ise"],
            "itse": d["itse"], "coupling": d["coupling"],
            "max_error_after": max_error_after(res)}


def _search(s: FpSearchResult) -> dict:
    return {"fp_tolerated": s.fp_tolerated, "fp_failed": s.fp_failed, "paper_fp": s.paper_fp,
            "trajectory_ceiling": s.trajectory_ceiling, "global_ceiling": s.global_ceiling,
            "tol": s.tol, "tolerated_error": s.criterion.tolerated_error, "note": s.note}


def _analysis(data: Mapping) -> dict:
    """poles.json's content without the poles of every point (the report shows summaries)."""
    if not data:
        return {}
    nominal = {k: {n: d[n] for n in ("max_real", "slowest", "least_damped")}
               for k, d in data["nominal"].items()}
    found = {**{k: data[k] for k in ("surface", "points_t", "fp_ceiling", "fp_table",
                                     "settings")}, "nominal": nominal,
             "not_analysed": data.get("not_analysed", {}), "failed": data.get("failed", {})}
    if "sampled" in data:
        found["sampled"] = _sampled(data["sampled"])
    return found


def _sampled(data: Mapping) -> dict:
    """sampled.json's content without the poles of every point, the scans and the runs."""
    nominal = {k: {"at": [{n: a[n] for n in ("dt", "radius", "margins", "slowest")}
                          for a in d["at"]],
                   "dt_limit": d["dt_limit"]} for k, d in data["nominal"].items()}
    return {**{k: data[k] for k in ("dts", "fp_limits", "limit_table", "settings")},
            "nominal": nominal}


def _uncertainty(rep: StudyResults) -> dict | None:
    """The uncertainty sweep's summary, spec, time and figure names (None: not run)."""
    u = rep.uncertainty
    if u is None:
        return None
    # a JSON round trip: the stored data must render the same as the live one
    as_json = json.loads(json.dumps({"summary": u.summary, "spec": u.spec}, default=float))
    return {**as_json, "wall_time": u.wall_time,
            "figures": {k: Path(rep.files[f"uncertainty_{k}"]).name for k in ("success", "ecdf")
                        if f"uncertainty_{k}" in rep.files}}


def _forensics(data: Mapping) -> dict | None:
    """forensics.json's content without the per-hypothesis detail the report omits."""
    if not data:
        return None
    hyps = [{k: v for k, v in h.items() if k not in _FORENSIC_DETAIL}
            for h in data["hypotheses"]]
    return json.loads(json.dumps({**data, "hypotheses": hyps}, default=float))


def _plain(value):
    """A gain as JSON: a pair as a list, a number as a float, anything else as its text."""
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    return str(value)


def _gains(spec) -> dict:
    """The gains of the spec's controller (a law of your own may report none)."""
    return {name: _plain(value) for name, value in spec.build().gains().items()}


def collect_report_data(rep: StudyResults) -> dict:
    """Everything the report states, from one reproduction, as JSON-ready data.

    The report is rendered from this alone (:func:`~.report_page.build_report`),
    so the same data stored beside docs/results.md regenerates that page exactly.
    """
    return {
        "commit": _commit(),
        "date": datetime.date.today().isoformat(),
        "quick": rep.quick,
        "wall_time": rep.wall_time,
        "steps": rep.steps,
        "specs": [{"key": s.key, "controller": s.controller, "label": s.label,
                   "paper": s.paper, "gains": _gains(s)} for s in rep.specs],
        "table1": {k: _run(r) for k, r in rep.table1.items()},
        "experiment2": {k: _run(r) for k, r in rep.experiment2.items()},
        "searches": {k: _search(s) for k, s in rep.searches.items()},
        "failed_searches": dict(rep.failed_searches),
        "probes": [{"key": p.key, "baseline": p.baseline, "what": p.what,
                    "difference": p.difference.name, "run": _run(r)}
                   for p, r in rep.probe_results.values()],
        "analysis": _analysis(rep.analysis.poles),
        "uncertainty": _uncertainty(rep),
        "forensics": _forensics(rep.forensics.data),
        "tuned": rep.tuned,
        "figures": {k: Path(rep.files[k]).name for k in REPORT_FIGURES
                    if k in rep.files and Path(rep.files[k]).exists()},
        "files": sorted({Path(p).name for p in rep.files.values()}),
    }
