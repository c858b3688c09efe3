"""The sweep's report: document blocks from summary.json, written as a self-contained report.html."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from .document import Figure, Heading, Table, Text, to_html
from .sweep_figures import plot_ise_ecdf, plot_success

__all__ = ["sweep_blocks", "write_sweep_report", "setup_text", "verdict_text"]


def _num(v, digits: int = 4) -> str:
    return "-" if v is None else f"{v:.{digits}g}"


def _describe(u: Mapping) -> str:
    d = u["distribution"]
    if d == "uniform":
        law = f"U({u['low']:g}, {u['high']:g})"
    elif d == "normal":
        law = f"N({u['mean']:g}, {u['std']:g}^2)"
    elif d == "lognormal":
        law = f"exp({u['mu']:g} + {u['sigma']:g} z)"
    else:
        law = "one of " + ", ".join(f"{v:g}" for v in u["values"])
    return f"`{u['name']}` = {u['nominal']:g} x {law}"


def setup_text(spec: Mapping) -> str:
    """One paragraph saying what the sweep varied, from the canonical spec."""
    parts = [f"{len(spec['controllers'])} controllers x {spec['samples']} samples"
             + (f" x dt in {{{', '.join(f'{d:g}' for d in spec['dts'])}}} s"
                if spec["dt_gridded"] else f" at dt = {spec['dts'][0]:g} s")
             + f", {spec['t_end']:g} s per run, seed {spec['seed']}."]
    if spec["uncertain"]:
        parts.append("Uncertain plant parameters (factors of the nominal value, drawn per "
                     "sample and shared by every controller): "
                     + "; ".join(_describe(u) for u in spec["uncertain"]) + ".")
    if spec["noise"]:
        parts.append(f"Measurement noise seen by the controllers: std {spec['noise'][0]:g} rad "
                     f"on q, {spec['noise'][1]:g} rad/s on qd, white, per step.")
    if spec["limits"]:
        parts.append(f"Torques saturate at +-{spec['limits'][0]:g} and "
                     f"+-{spec['limits'][1]:g} N.m.")
    if spec["perturbation"]:
        fp, tp = spec["perturbation"]
        parts.append(f"FP = {fp:g} on the plant from t = {tp:g} s.")
    for key, grid in spec["gain_grid"].items():
        parts.append(f"Gain grid of {key}: " + ", ".join(f"{n} in {v}" for n, v in grid.items())
                     + ".")
    parts.append(f"A run succeeds when it reaches t_end and its tracking-error norm stays "
                 f"below {spec['max_error']:g} m from t = {spec['after']:g} s on.")
    return " ".join(parts)


def _success_table(summary: Mapping):
    failures = ["off-track", "diverged", "rejected"]
    if any(c["status_counts"].get("error") for c in summary["controllers"]):
        failures.append("error")  # a controller's own code raised: shown only when it did
    rows = []
    for c in summary["controllers"]:
        counts = c["status_counts"]
        lo, hi = c["wilson95"]
        rows.append((c["label"], str(c["runs"]), _num(c["p_success"], 3),
                     f"[{_num(lo, 3)}, {_num(hi, 3)}]",
                     *(str(counts.get(s, 0)) for s in failures),
                     _num(c["ise"].get("median")), _num(c["ise"].get("p90"))))
    return Table(("controller", "runs", "P(success)", "95 % Wilson interval",
                  *failures, "median ISE", "90 % ISE"),
                 tuple(rows), "Success per controller; ISE = ISE_x + ISE_y (m^2 s) of "
                 "the runs that reached t_end.")


def _sensitivity_table(summary: Mapping):
    quantities = [q for q in summary["quantities"]
                  if any(q in c["sensitivity"] for c in summary["controllers"])]
    if not quantities:
        return []
    rows = []
    for c in summary["controllers"]:
        cells = []
        for q in quantities:
            s = c["sensitivity"].get(q, {})
            cells.append(f"{_num(s.get('success'), 2)} / {_num(s.get('ise'), 2)}")
        rows.append((c["label"], *cells))
    return [Table(("controller", *quantities), tuple(rows),
                        "Sensitivity: Spearman rank correlation of each quantity with success "
                        "/ with ISE (completed runs). '-': undefined (a constant).")]


def _worst_table(summary: Mapping):
    rows = []
    for c in summary["controllers"]:
        for w in c["worst"][:3]:
            values = ", ".join(f"{q} = {w[q]:.5g}" for q in summary["quantities"]
                               if w.get(q) is not None)
            rows.append((c["label"], w["run_id"], str(w["sample"]), w["status"],
                         _num(w["t_fail"]), _num(w["max_error"]), _num(w["ise"]), values))
    return Table(("controller", "run_id", "sample", "status", "t_fail (s)",
                        "max error (m)", "ISE", "values"), tuple(rows),
                       "Worst runs per controller: early stops first, then the largest error.")


def _group_table(summary: Mapping):
    groups = summary.get("groups") or []
    if not groups:
        return []
    cols = [k for k in groups[0] if k not in ("controller", "runs", "successes", "p_success",
                                               "wilson95", "ise_median")]
    rows = tuple((g["controller"], *(_num(g[c]) for c in cols), str(g["runs"]),
                  _num(g["p_success"], 3),
                  f"[{_num(g['wilson95'][0], 3)}, {_num(g['wilson95'][1], 3)}]",
                  _num(g["ise_median"])) for g in groups)
    return [Table(("controller", *cols, "runs", "P(success)", "95 % interval",
                         "median ISE"), rows, "Success per grid point.")]


def _strongest(c: Mapping, what: str):
    ranked = [(abs(v[what]), q, v[what]) for q, v in c["sensitivity"].items()
              if v.get(what) is not None]
    return max(ranked)[1:] if ranked else None


def verdict_text(summary: Mapping) -> str:
    """Controllers ranked by success probability, then median ISE, and what drives each."""
    rows = [c for c in summary["controllers"] if c["runs"]]
    ranked = sorted(rows, key=lambda c: (-c["p_success"],
                                         c["ise"].get("median") or float("inf")))
    parts = ["Ranked by the probability of success, then by the median ISE: " + "; ".join(
        f"{c['label']} (P = {c['p_success']:.2f}, 95 % [{c['wilson95'][0]:.2f}, "
        f"{c['wilson95'][1]:.2f}], median ISE {_num(c['ise'].get('median'), 3)})"
        for c in ranked) + "."]
    drivers = []
    for c in ranked:
        ise, ok = _strongest(c, "ise"), _strongest(c, "success")
        text = []
        if ok is not None:
            text.append(f"success depends most on `{ok[0]}` (rho = {ok[1]:+.2f})")
        if ise is not None:
            text.append(f"ISE on `{ise[0]}` (rho = {ise[1]:+.2f})")
        if text:
            drivers.append(f"{c['label']}: " + ", ".join(text))
    if drivers:
        parts.append("Strongest rank correlations: " + "; ".join(drivers) + ".")
    return " ".join(parts)


def sweep_blocks(summary: Mapping, spec: Mapping, figures: Mapping[str, Path],
                 level: int = 2) -> list:
    """The report's blocks; ``level`` is the heading level of its sections."""
    fig = [Figure(Path(figures[k]), cap) for k, cap in (
        ("success", "Success probability per controller with its 95 % Wilson interval"),
        ("ecdf", "ECDF of ISE per controller"))
        if k in figures and Path(figures[k]).exists()]
    return [
        Heading("Setup", level), Text(setup_text(spec)),
        Heading("Success and ISE", level), Text(verdict_text(summary)),
        _success_table(summary), *fig,
        *([Heading("Sensitivity", level)] if _sensitivity_table(summary) else []),
        *_sensitivity_table(summary), *_group_table(summary),
        Heading("Worst runs", level), _worst_table(summary),
        Text("The full table is `runs/` (Parquet): `pandas.read_parquet(DIR / \"runs\")`. "
                   "A row reruns alone with `scara-cosim run --controller KEY --t-end T --dt "
                   "DT --plant NAME=VALUE ...` with the values of its columns (noise and "
                   "saturation: `scara_cosim.sweep.rerun`)."),
    ]


def write_sweep_report(out: Path, summary: Mapping, spec: Mapping) -> dict[str, Path]:
    """Figures and the self-contained ``report.html`` in ``out``; returns name to path."""
    out = Path(out)
    files = {"success": plot_success(summary, out / "success.png"),
             "ecdf": plot_ise_ecdf(summary, out / "ise_ecdf.png")}
    title = f"scara-cosim sweep: {summary['name']}"
    blocks = [Heading(title, 1),
              Text(f"{summary['runs']} runs, spec hash `{summary['spec_hash'][:12]}`. "
                         "Every number here was computed from this sweep's table.")]
    blocks += sweep_blocks(summary, spec, files)
    page = out / "report.html"
    page.write_text(to_html(blocks, title), encoding="utf-8")
    files["report"] = page
    return files
