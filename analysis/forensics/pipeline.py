"""The forensics run: every hypothesis of the chosen rows fitted to the paper, then forensics.json."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from scara_cosim.experiments import experiment, write_json
from scara_cosim.fmu import fmu_path
from scara_cosim.paper import paper_row

from .catalogue import ROWS, row_hypotheses
from .choices import Setting
from .fit import Evaluator, FitResult, Mapper, fit_hypothesis, round_significant, serial_map
from .hypotheses import Hypothesis
from .record import hypothesis_record, row_summary
from .runs import INDEXES

__all__ = ["FitSettings", "FULL", "QUICK", "parse_rows", "run_forensics", "write_forensics"]

#: Name of the hypothesis whose eps the other rows reuse as "the PD+G friction".
PDG_FRICTION_FIT = "pdg-friction-smooth-fit"


@dataclasses.dataclass(frozen=True)
class FitSettings:
    """How hard each hypothesis is fitted (see :func:`~analysis.forensics.fit.fit_hypothesis`)."""

    n_local: int = 2
    max_nfev: int = 20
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
    """
    items = [s.strip() for s in (text.split(",") if isinstance(text, str) else text)]
    items = [s for s in items if s]
    if not items:
        raise ValueError(f"no rows given; choose from {', '.join(ROWS)}")
    for s in items:
        if s not in ROWS:
            raise ValueError(f"row {s!r} is not one of {', '.join(sorted(ROWS))}")
    return tuple(dict.fromkeys(items))


def _target(row: str) -> tuple[float, ...]:
    paper = paper_row(row)
    return tuple(paper[k][a] for k, a in INDEXES)


def _fit_all(hyps: Sequence[Hypothesis], evaluator: Evaluator, settings: FitSettings,
             concurrency: int, speculative: bool,
             progress: Callable[[int, int], None] | None) -> list[FitResult]:
    def one(h: Hypothesis) -> FitResult:
        return fit_hypothesis(h, _target(h.row), evaluator, n_local=settings.n_local,
                              max_nfev=settings.max_nfev, step=settings.step,
                              tol=settings.tol, good_enough=settings.good_enough,
                              speculative=speculative)

    out: list[FitResult] = []
    if concurrency <= 1:
        for i, h in enumerate(hyps):
            out.append(one(h))
            if progress:
                progress(i + 1, len(hyps))
        return out
    with ThreadPoolExecutor(max_workers=concurrency) as pool:
        for i, res in enumerate(pool.map(one, hyps)):
            out.append(res)
            if progress:
                progress(i + 1, len(hyps))
    return out


def run_forensics(rows: Sequence[str] = tuple(ROWS), *, quick: bool = False,
                  mapper: Mapper = serial_map, concurrency: int = 1,
                  speculative: bool = False, fmu: str | None = None,
                  progress: Callable[[str], Callable[[int, int], None] | None] | None = None,
                  settings: FitSettings | None = None, t_end: float | None = None) -> dict:
    """Fit every hypothesis of ``rows`` and return the forensics.json content.

    PD+G runs first when chosen: its smooth-friction fit gives the friction width the
    other rows try as "the same plant".

    Parameters
    ----------
    rows : sequence of str
        Rows of Table 1 ("pd", "pdg", "id", "smcd").
    quick : bool
        Tenfold shorter runs and light fits: checks the pipeline, explains nothing.
    mapper : callable
        The map the runs go through (:func:`serial_map`, or a parallel engine's).
    concurrency : int
        Hypotheses fitted at once (threads submitting to ``mapper``); use about the
        number of workers behind the map.
    speculative : bool
        See :func:`~analysis.forensics.fit.fit_hypothesis`.
    fmu : str, optional
        FMU path.
    progress : callable, optional
        ``progress(label)`` returns a ``(done, total)`` callback for a row.
    settings : FitSettings, optional
        Default :data:`QUICK` or :data:`FULL`.
    t_end : float, optional
        Run length; experiment 1's (130 s, or 13 s when quick) when omitted.
    """
    wall = time.perf_counter()
    rows = parse_rows(rows)
    settings = settings or (QUICK if quick else FULL)
    setting = Setting(t_end=t_end or experiment(1, quick).t_end, fmu=str(fmu or fmu_path()))
    evaluator = Evaluator(mapper)
    records: list[dict] = []
    for row in sorted(rows, key=list(ROWS).index):
        hyps = row_hypotheses(row, setting)
        bar = progress(row) if progress else None
        fits = _fit_all(hyps, evaluator, settings, concurrency, speculative, bar)
        records += [hypothesis_record(f) for f in fits]
        if row == "pdg":
            setting = _pdg_friction(setting, fits)
    return {
        "hypotheses": records,
        "rows": row_summary(records),
        "setting": {"t_end": setting.t_end, "quick": quick, "rows": list(rows),
                    "friction_eps_reused": setting.friction_eps,
                    "friction_eps_source": setting.friction_eps_source,
                    "fit": dataclasses.asdict(settings)},
        "runs": evaluator.runs, "run_time": evaluator.run_time,
        "wall_time": time.perf_counter() - wall,
    }


def _pdg_friction(setting: Setting, fits: Sequence[FitResult]) -> Setting:
    fit = next((f for f in fits if f.hypothesis.name == PDG_FRICTION_FIT), None)
    if fit is None or not fit.indexes.ok:
        return setting
    eps = round_significant(fit.values["eps"], 2)
    return dataclasses.replace(setting, friction_eps=eps,
                               friction_eps_source="the PD+G smooth-friction fit, rounded")


def write_forensics(out: Path, data: dict) -> Path:
    """Write ``out/forensics.json`` and return its path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return write_json(out / "forensics.json", data)
