"""Run the whole pole analysis and write poles.json, the figures and a Markdown section."""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from scara_cosim.experiments import as_spec
from scara_cosim.fmu import fmu_path

from . import plots
from .fp_sweep import fp_ceiling, fp_table, linear_stability_limit, sweep_fp, time_domain_limits
from .linearize import ANALYSED_CONTROLLERS, controller_poles, linearisation_points
from .surface import PAPER_SURFACE, analyse_surface, design_surface

__all__ = ["write_analysis", "main_analyse"]

#: Point counts, FP grid sizes and bisection tolerances of the two run sizes.
_SIZES = {False: {"n_points": 48, "n_fp": 16, "tol": 0.1},
          True: {"n_points": 24, "n_fp": 6, "tol": 0.5}}


def _c(z: complex) -> list[float]:
    return [float(z.real), float(z.imag)]


def _fmt_pole(z: complex) -> str:
    if abs(z.imag) < 1e-9:
        return f"{z.real:.4f}"
    return f"{z.real:.4f} ± {abs(z.imag):.4f}j"


def _fmt_fp(v: float | None, none: str = "—") -> str:
    return none if v is None else f"{v:.2f}"


def _load_robustness(out_dir: Path, robustness) -> Mapping | None:
    if robustness is not None:
        return robustness
    path = out_dir / "robustness.json"
    if not path.exists():
        return None
    data = json.loads(path.read_text(encoding="utf-8"))
    # Accept either {name: result} or {"results": {name: result}}.
    data = data.get("results", data) if isinstance(data, dict) else None
    return {k: v for k, v in (data or {}).items() if isinstance(v, dict)} or None


def write_analysis(out_dir: str | Path, quick: bool = False,
                   controllers: Sequence = ANALYSED_CONTROLLERS,
                   robustness: Mapping | None = None) -> dict:
    """Compute the surface, nominal poles and FP sweep; write poles.json, PNGs, analysis.md.

    Parameters
    ----------
    out_dir : str or Path
        Output folder (created).
    quick : bool
        24 points, 6 FP values and tolerance 0.5 instead of 48 points, 16 values, 0.1.
    controllers : sequence of str or ControllerSpec
        Registry names (the paper's gains) or specs of variants; results by name or key.
    robustness : mapping, optional
        Time-domain FP search results by controller (``FpSearchResult`` or its dict);
        when omitted, ``out_dir/robustness.json`` is read if it exists.

    Returns
    -------
    dict
        The content of poles.json, plus ``"files"``: the paths written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    size = _SIZES[bool(quick)]
    fmu = fmu_path()
    points = linearisation_points(size["n_points"])
    surface = analyse_surface(**PAPER_SURFACE)
    lp_d, li_d = design_surface(PAPER_SURFACE["ld"], 1.2, surface.omega_n)
    designed = analyse_surface(lp_d, li_d, PAPER_SURFACE["ld"])
    laws = {spec.key: spec.build() for spec in map(as_spec, controllers)}
    nominal = {k: controller_poles(c, points, fmu=fmu) for k, c in laws.items()}
    ceiling = fp_ceiling()
    fps = np.linspace(1.0, ceiling - 0.01, size["n_fp"])
    sweeps = {k: sweep_fp(c, fps, points, fmu=fmu, key=k) for k, c in laws.items()}
    limits = {k: linear_stability_limit(c, points, tol=size["tol"], sweep=sweeps[k], fmu=fmu,
                                        key=k) for k, c in laws.items()}
    td = time_domain_limits(_load_robustness(out, robustness))
    table = fp_table(limits, td)

    files = {"pole_map": out / "pole_map.png", "pole_migration": out / "pole_migration.png",
             "max_real_vs_fp": out / "max_real_vs_fp.png"}
    plots.plot_pole_maps(nominal, files["pole_map"])
    plots.plot_pole_migration(sweeps, files["pole_migration"])
    plots.plot_max_real_vs_fp(sweeps, limits, files["max_real_vs_fp"])

    data = {
        "surface": {"paper": surface.to_dict(), "designed_zeta_1_2": designed.to_dict()},
        "points_t": [p.t for p in points],
        "fp_ceiling": ceiling,
        "nominal": {
            n: {"fp": cp.fp,
                "poles": [[_c(z) for z in p.poles] for p in cp.points],
                "damping": [p.damping.tolist() for p in cp.points],
                "wn": [p.wn.tolist() for p in cp.points],
                "max_real": cp.max_real,
                "slowest": {"t": cp.slowest[0], "pole": _c(cp.slowest[1])},
                "least_damped": {"t": cp.least_damped[0], "pole": _c(cp.least_damped[1]),
                                 "damping": cp.least_damped[2]}}
            for n, cp in nominal.items()},
        "fp_sweep": {n: {"fp": list(sw.fps), "max_real": sw.max_real.tolist()}
                     for n, sw in sweeps.items()},
        "fp_table": [{"controller": r.controller, "linear_limit": r.linear_limit,
                      "linear_stable_to_ceiling": r.linear_stable_to_ceiling,
                      "linear_tol": r.linear_tol, "linear_fp_stable": limits[r.controller].fp_stable,
                      "time_domain": r.time_domain, "paper": r.paper, "ceiling": r.ceiling}
                     for r in table],
        "settings": {"quick": bool(quick), **size, "eps": 1e-7, "richardson": True},
    }
    (out / "poles.json").write_text(json.dumps(data, indent=1), encoding="utf-8")
    files["poles"] = out / "poles.json"
    files["markdown"] = out / "analysis.md"
    files["markdown"].write_text(_markdown(surface, designed, nominal, table, limits, size,
                                           len(points)), encoding="utf-8")
    data["files"] = {k: str(v) for k, v in files.items()}
    return data


def _markdown(surface, designed, nominal, table, limits, size, n_points) -> str:
    lines = [
        "## Linear analysis: sliding surface and frozen-time poles",
        "",
        "### The SMCD sliding surface (paper eq. 18)",
        "",
        surface.summary(),
        "",
        "The paper's condition for distinct real roots is therefore **not met** by its own "
        "gains: on the surface the joint error is a nearly undamped oscillation at "
        f"{surface.omega_n:.2f} rad/s that decays with a {surface.decay_time_constant:.0f} s "
        "time constant. For comparison, a surface with the same ld and omega_n and zeta = 1.2 "
        f"(`design_surface`) needs lp = {designed.lp:.3f}, li = {designed.li:.3f}: "
        + ", ".join(_fmt_pole(r) for r in designed.roots) + ".",
        "",
        "### Frozen-time poles on the flower (nominal plant)",
        "",
        f"Each loop (the FMU through model exchange, the controller objects of the "
        f"co-simulation, joined by `control.interconnect`) is linearised with "
        f"`control.linearize` at {n_points} points of one period of the flower, with the state "
        "on the reference (integral states 0, so s = 0) and the reference row as input. The "
        "points are not equilibria: the eigenvalues of A there are *frozen-time* poles. "
        "Coulomb friction is constant in a sliding mode and drops out of A; samples where a "
        "reference joint velocity is near 0 (stiction, no linearisation) are shifted.",
        "",
        "| controller | max Re | slowest pole (t) | least damped pole | its damping |",
        "|---|---|---|---|---|",
    ]
    for name, cp in nominal.items():
        ts, ps = cp.slowest
        tl, pl, zl = cp.least_damped
        lines.append(f"| {name} | {cp.max_real:.4f} | {_fmt_pole(ps)} (t = {ts:.1f} s) | "
                     f"{_fmt_pole(pl)} (t = {tl:.1f} s) | {zl:.4f} |")
    lines += [
        "",
        "With the exact model the inverse-dynamics loop has the poles of s^2 + Kv s + Kp "
        "and the joint-space SMCD the two surface roots plus the reaching-law pole "
        "-delta/beta per joint, at every point. The task-space SMCD's error dynamics are "
        "the same in Cartesian coordinates, but that change of coordinates depends on time, "
        "so its frozen-time poles in joint coordinates differ slightly.",
        "",
        "### Linear stability limit in FP",
        "",
        f"Plant FP set from t = 0, controllers nominal; smallest FP at which some pole "
        f"reaches Re >= 0 at some point, by a {size['n_fp']}-value scan and bisection to a "
        f"bracket of width <= {size['tol']} on [1, {table[0].ceiling:.2f}] (the ceiling where M stops being "
        "positive definite, SPEC 1).",
        "",
        "| controller | linear limit | time-domain largest tolerated | paper |",
        "|---|---|---|---|",
    ]
    for row in table:
        lin = ("stable to the ceiling" if row.linear_stable_to_ceiling
               else f"{row.linear_limit:.2f} (stable at {limits[row.controller].fp_stable:.2f})")
        lines.append(f"| {row.controller} | {lin} | {_fmt_fp(row.time_domain, 'not run')} | "
                     f"{_fmt_fp(row.paper)} |")
    lines += [
        "",
        "A frozen-time pole in the right half plane is a local, linear statement: the "
        "time-domain criterion (run completes, error below the bound) may still tolerate "
        "the FP, since the saturating reaching law s/(|s| + beta) and the moving reference "
        "are outside the linearisation.",
        "",
    ]
    return "\n".join(lines)


def main_analyse(argv: Sequence[str] | None = None) -> int:
    """Command-line entry: ``analyse --out DIR [--quick] [--robustness FILE]``.

    Returns the exit status (0).
    """
    parser = argparse.ArgumentParser(prog="scara-cosim analyse",
                                     description="sliding surface and frozen-time pole analysis")
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--quick", action="store_true", help="fewer points and FP values")
    parser.add_argument("--robustness", help="robustness.json of a time-domain FP search")
    parser.add_argument("--controllers", nargs="+", default=list(ANALYSED_CONTROLLERS))
    args = parser.parse_args(argv)
    rob = None
    if args.robustness:
        rob = json.loads(Path(args.robustness).read_text(encoding="utf-8"))
    data = write_analysis(args.out, quick=args.quick, controllers=args.controllers,
                          robustness=rob)
    print(f"wrote {', '.join(data['files'].values())}")
    return 0
