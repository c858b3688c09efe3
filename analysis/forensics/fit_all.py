"""The forensics run: every hypothesis of the chosen rows fitted to the paper, then forensics.json."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

from scara_cosim.sim.result_file import write_json
from scara_cosim.study import experiment
from scara_cosim.study.experiments import TOLERATED_ERROR
from scara_cosim.fmi import resolve_fmu
from scara_cosim.report import Drawer

from ..settings import FORENSICS_QUICK_T_END as QUICK_T_END
from .catalogue import ROWS, row_hypotheses
from .choices import Setting
from .fit import Evaluator, FitResult, RunMapper, fit_hypothesis, serial_map
from .hypotheses import Hypothesis
from .consistency import consistent_friction, friction_table, start_pose_check
from .record import best_of_row, hypothesis_record, paper_target, row_summary
from .runs import ForensicRun
from .thresholds import CRITERIA, judge_criteria, scan_fp, scan_record, scan_tasks

__all__ = ["FitSettings", "FULL", "QUICK", "parse_rows", "run_forensics", "write_forensics",
           "write_forensics_outputs", "RESIDUALS_PNG", "QUICK_T_END"]

#: File name of the residual figure next to forensics.json.
RESIDUALS_PNG = "forensics_residuals.png"

@dataclasses.dataclass(frozen=True)
class FitSettings:
    """How hard each hypothesis is fitted (see :func:`~scara_cosim.analysis.forensics.fit.fit_hypothesis`)."""

    n_local: int | None = None
    max_nfev: int = 12
    tol: float = 1e-5
    step: float = 1e-3
    good_enough: float = 0.01


FULL = FitSettings()
QUICK = FitSettings(n_local=1, max_nfev=4, tol=1e-3)


def parse_rows(text: str | Iterable[str]) -> tuple[str, ...]:
    """Rows from ``"pd,pdg"`` or an iterable, in the order given, without repeats.

    Raises
    ------
    ValueError
        Naming the first unknown row and the accepted ones.

    See Also
    --------
    run_forensics : fits the rows.

    Examples
    --------
    >>> from scara_cosim.analysis.forensics import parse_rows
    >>> parse_rows("pd,smcd")
    ('pd', 'smcd')
    """
    items = [s.strip() for s in (text.split(",") if isinstance(text, str) else text)]
    items = [s for s in items if s]
    if not items:
        raise ValueError(f"no rows given; choose from {', '.join(ROWS)}")
    for s in items:
        if s not in ROWS:
            raise ValueError(f"row {s!r} is not one of {', '.join(sorted(ROWS))}")
    return tuple(dict.fromkeys(items))


def _fit_all(hyps: Sequence[Hypothesis], evaluator: Evaluator, settings: FitSettings,
             concurrency: int, speculative: bool,
             progress: Callable[[int, int], None] | None,
             on_fit: Callable[[FitResult], None] | None) -> list[FitResult]:
    def one(h: Hypothesis) -> FitResult:
        return fit_hypothesis(h, paper_target(h.row), evaluator, n_local=settings.n_local,
                              max_nfev=settings.max_nfev, step=settings.step,
                              tol=settings.tol, good_enough=settings.good_enough,
                              speculative=speculative)

    def done(i: int, fit: FitResult) -> None:
        if on_fit:
            on_fit(fit)
        if progress:
            progress(i + 1, len(hyps))

    if concurrency <= 1:
        out = []
        for i, h in enumerate(hyps):
            out.append(one(h))
            done(i, out[-1])
        return out
    # The costliest first, so that no long fit is left running alone at the end.
    order = sorted(range(len(hyps)), key=lambda k: (-hyps[k].n_free,
                                                    hyps[k].fixed.get("loop") != "continuous"))
    with ThreadPoolExecutor(max_workers=concurrency) as pool:
        futures = {pool.submit(one, hyps[k]): k for k in order}
        results: dict[int, FitResult] = {}
        for i, fut in enumerate(as_completed(futures)):
            results[futures[fut]] = fut.result()
            done(i, results[futures[fut]])
    return [results[k] for k in range(len(hyps))]


def run_forensics(rows: Sequence[str] = tuple(ROWS), *, quick: bool = False,
                  mapper: RunMapper = serial_map, concurrency: int = 1,
                  speculative: bool = False, fmu: str | None = None,
                  progress: Callable[[str], Callable[[int, int], None] | None] | None = None,
                  settings: FitSettings | None = None, t_end: float | None = None,
                  thresholds: bool = True,
                  on_fit: Callable[[FitResult], None] | None = None) -> dict:
    """Fit every hypothesis of ``rows`` and return the forensics.json content.

    Parameters
    ----------
    rows : sequence of str
        Rows of Table 1 ("pd", "pdg", "id", "smcd").
    quick : bool
        :data:`QUICK_T_END`-s runs and light fits: checks the pipeline, explains nothing.
    mapper : callable
        The map the runs go through (:func:`serial_map`, or a parallel engine's).
    concurrency : int
        Hypotheses fitted at once (threads submitting to ``mapper``); use about the
        number of workers behind the map.
    speculative : bool
        See :func:`~scara_cosim.analysis.forensics.fit.fit_hypothesis`.
    fmu : str, optional
        FMU path.
    progress : callable, optional
        ``progress(label)`` returns a ``(done, total)`` callback for a phase
        ("hypotheses", then "FP criteria").
    settings : FitSettings, optional
        Default :data:`QUICK` or :data:`FULL`.
    t_end : float, optional
        Run length; experiment 1's (130 s; :data:`QUICK_T_END` when quick) when omitted.
    thresholds : bool
        Also scan the tolerance criteria of experiment 2 (hypothesis 6), with each row's
        printed run and its best explanation.
    on_fit : callable, optional
        Called with each :class:`FitResult` as soon as it is done.
    """
    wall = time.perf_counter()
    rows = parse_rows(rows)
    settings = settings or (QUICK if quick else FULL)
    length = QUICK_T_END if quick else experiment(1).t_end
    setting = Setting(t_end=t_end or length, fmu=str(resolve_fmu(fmu)))
    evaluator = Evaluator(mapper)
    hyps = [h for row in rows for h in row_hypotheses(row, setting)]
    bar = progress("hypotheses") if progress else None
    fits = _fit_all(hyps, evaluator, settings, concurrency, speculative, bar, on_fit)
    records = [hypothesis_record(f) for f in fits]
    fits_by_row = {row: [f for f in fits if f.hypothesis.row == row] for row in rows}
    table = friction_table(records)
    law = (consistent_friction(table) or {}).get("law")
    consistency = {"friction": table, "friction_law": law,
                   "start_pose": start_pose_check(fits, records, evaluator, law)}
    scan = None
    if thresholds:
        scan = _thresholds(fits_by_row, records, mapper, quick, setting.t_end, law,
                           progress("FP criteria") if progress else None)
    return {
        "hypotheses": records,
        "rows": row_summary(records, law),
        "thresholds": scan,
        "consistency": consistency,
        "setting": {"t_end": setting.t_end, "quick": quick, "rows": list(rows),
                    "smooth_friction_eps": setting.friction_eps,
                    "fit": dataclasses.asdict(settings)},
        "runs": evaluator.runs, "run_time": evaluator.run_time,
        "wall_time": time.perf_counter() - wall,
    }


def _thresholds(fits_by_row: dict[str, list[FitResult]], records: Sequence[dict],
                mapper: RunMapper, quick: bool, t_end: float, friction: str | None,
                bar: Callable[[int, int], None] | None) -> dict:
    """Hypothesis 6 on the rows' printed runs and on their best explanations."""
    exp2 = experiment(2)
    if quick:
        exp2 = dataclasses.replace(exp2, t_end=2.0 * QUICK_T_END, t_perturb=QUICK_T_END)
    span = exp2.t_end - exp2.t_perturb
    sets: dict[str, dict[str, ForensicRun]] = {"as_printed": {}, "best": {}}
    chosen: dict[str, str] = {}
    for row, fits in fits_by_row.items():
        sets["as_printed"][row] = fits[0].hypothesis.config(fits[0].values)
        best = best_of_row([r for r in records if r["row"] == row], friction)
        fit = next((f for f in fits if best and f.hypothesis.name == best["name"]), fits[0])
        sets["best"][row] = fit.hypothesis.config(fit.values)
        chosen[row] = fit.hypothesis.name
    # Experiment 2 is a sampled run whatever the loop of the hypothesis; the sums do not
    # enter the criteria. A row whose explanation is its printed run is scanned once.
    unique: dict[tuple[str, ForensicRun], None] = {}
    for configs in sets.values():
        for row, c in configs.items():
            unique[(row, c.replace(t_end=exp2.t_end, loop="sampled", rule="trapezoid"))] = None
    tasks = [t for (row, c) in unique for t in scan_tasks(
        {row: c}, quick=quick, t_perturb=exp2.t_perturb, t_end=exp2.t_end, prefix=row)]
    # the scans counted as they end (a mapper of the plain contract, without a bar)
    results = dict(zip(unique, mapper(scan_fp, tasks, progress=bar) if bar
                       else mapper(scan_fp, tasks)))
    bound = TOLERATED_ERROR
    out = {"t_perturb": exp2.t_perturb, "t_end": exp2.t_end, "best_hypotheses": chosen}
    for name, configs in sets.items():
        scans = {row: results[(row, c.replace(t_end=exp2.t_end, loop="sampled",
                                              rule="trapezoid"))]
                 for row, c in configs.items()}
        out[name] = {"scans": {r: scan_record(v, CRITERIA[0], bound, span)
                               for r, v in scans.items()},
                     **judge_criteria(scans, span=span)}
    return out


def write_forensics(out: Path, data: dict) -> Path:
    """Write ``out/forensics.json`` and return its path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return write_json(out / "forensics.json", data)


def write_forensics_outputs(out: Path, data: dict,
                            drawer: Drawer | None = None) -> dict[str, Path]:
    """forensics.json and the residual figure in ``out``; returns name to path.

    The figure is drawn by ``drawer`` (here, before returning, when omitted).
    """
    from .residual_figure import plot_residuals  # matplotlib only when drawing

    files = {"forensics": write_forensics(out, data),
             "forensics_residuals": Path(out) / RESIDUALS_PNG}
    (drawer or Drawer(background=False)).submit(plot_residuals, data,
                                                files["forensics_residuals"])
    return files
