"""Hypothesis 6: is there one stated tolerance criterion under which the paper's four FP values all come out?

Experiment 2 runs 260 s with FP on the plant from 130 s. For each controller the first
half is simulated once and each candidate FP replays the second half from a snapshot
(as the FP search does); each replay keeps the tracking-error norm as the maximum over
bins of 0.1 s. A criterion is then a window after the perturbation and a bound: the
controller tolerates FP when the run completes and the error stays below the bound in
the window. "Largest tolerated" follows the first-failure rule: every scanned FP up to it
passes.

Under a criterion with bound b, the paper's value FP_c comes out for controller c when
every scanned FP <= FP_c - delta passes and FP_c + delta fails, i.e. when
``L_c < b <= U_c`` with ``L_c`` the largest metric up to FP_c - delta and ``U_c`` the
metric at FP_c + delta. One criterion explains all four values exactly when the
intervals (L_c, U_c] have a common point.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import numpy as np

from scara_cosim.fmi import Plant
from scara_cosim.model import fp_ceiling
from scara_cosim.sim import Master
from scara_cosim.study import EXPERIMENTS
from scara_cosim.study.paper import PAPER_FP_TOLERATED

from .reference import run_reference
from .runs import ForensicRun

__all__ = ["FpScan", "PerturbedRun", "Criterion", "CRITERIA", "scan_grid", "scan_fp",
           "bound_interval", "judge_criteria", "scan_tasks", "scan_record"]

BIN = 0.1  # s: resolution of the kept error-norm series
#: Experiment 2's time after the perturbation, the window every criterion ends in.
_SPAN = EXPERIMENTS[2].t_end - EXPERIMENTS[2].t_perturb


@dataclasses.dataclass(frozen=True)
class FpScan:
    """One controller's FP scan (picklable).

    Attributes
    ----------
    key : str
        Name of the scan (row and hypothesis).
    config : ForensicRun
        The controller, plant and start of experiment 1's hypothesis.
    fps : tuple of float
        Candidate FP values, increasing.
    t_perturb, t_end : float
        Experiment 2's timing.
    """

    key: str
    config: ForensicRun
    fps: tuple[float, ...]
    t_perturb: float = EXPERIMENTS[2].t_perturb
    t_end: float = EXPERIMENTS[2].t_end


@dataclasses.dataclass(frozen=True)
class PerturbedRun:
    """The second half of experiment 2 at one FP.

    Attributes
    ----------
    fp : float
    status : str
        "ok" or "diverged" (FMU refused a step, error norm above 1 m, non-finite values).
    t_fail : float or None
    bins : ndarray
        Max error norm (m) over consecutive :data:`BIN`-s bins from t_perturb, up to the
        end or the failure.
    """

    fp: float
    status: str
    t_fail: float | None
    bins: np.ndarray


def scan_grid(paper_fp: float, quick: bool = False) -> tuple[float, ...]:
    """FP values to scan: a coarse grid to the ceiling, plus 0.5 and 5 % either side of the paper's."""
    top = fp_ceiling()
    coarse = np.linspace(1.0, top, 3 if quick else 7)
    near = [paper_fp - 0.05 * paper_fp, paper_fp - 0.5, paper_fp + 0.5, paper_fp + 0.05 * paper_fp]
    values = sorted({round(float(v), 6) for v in (*coarse, *near) if 1.0 <= v <= top})
    return tuple(values)


def _bins(t: np.ndarray, norm: np.ndarray, t0: float) -> np.ndarray:
    idx = np.floor((t - t0) / BIN + 1e-9).astype(int)
    out = np.full(idx.max() + 1 if idx.size else 0, -np.inf)
    np.maximum.at(out, idx, norm)
    return out


def scan_fp(task: FpScan, plant: Plant | None = None, stepper: str = "auto") -> list[PerturbedRun]:
    """Run ``task`` in this process: experiment 2's second half at every FP.

    ``plant`` is an instance to reuse (left open); one is made and closed otherwise.
    ``stepper`` is the co-simulation loop (:data:`scara_cosim.sim.steppers.STEPPERS`).
    """
    cfg = task.config
    own = plant is None
    plant = Plant(cfg.fmu) if own else plant
    master = Master(cfg.build_controller(), task.t_end, cfg.dt, plant=plant,
                    reference=run_reference(task.t_end, cfg.dt), stepper=stepper)
    out = []
    try:
        master.start(q0=cfg.q0, fp=1.0, t_perturb=task.t_perturb,
                     overrides=dict(cfg.plant) or None)
        master.run_until(task.t_perturb)
        snap = master.snapshot()
        for fp in task.fps:
            master.restore(snap, fp=fp)
            master.run_until()
            res = master.result()
            after = res.log.t >= task.t_perturb
            out.append(PerturbedRun(float(fp), res.status, res.t_fail,
                                    _bins(res.log.t[after], res.log.error_norm[after],
                                          task.t_perturb)))
    finally:
        master.free()  # its snapshot; the plant is not the master's own
        if own:
            plant.close()
    return out


@dataclasses.dataclass(frozen=True)
class Criterion:
    """Tolerated: the run completes and the error norm stays below a bound in a window.

    Attributes
    ----------
    name : str
    start, end : float
        Window in s after the perturbation; ``end`` None means to the end of the run.
    words : str
        The criterion in plain words, with the bound as ``b``.
    """

    name: str
    start: float
    end: float | None
    words: str

    def metric(self, run: PerturbedRun, span: float) -> float:
        """Largest error norm in the window; inf when the run failed before its end."""
        if run.status != "ok":
            return math.inf
        i0 = int(round(self.start / BIN))
        i1 = int(round((span if self.end is None else self.end) / BIN))
        window = run.bins[i0:max(i1, i0 + 1)]
        return float(window.max()) if window.size else math.inf


def _criteria() -> tuple[Criterion, ...]:
    out = [Criterion("peak", 0.0, None, "error norm below b from the perturbation to the end")]
    for w in (1.0, 5.0, 10.0, 30.0):
        out.append(Criterion(f"window-{w:g}s", 0.0, w, f"error norm below b for {w:g} s "
                             "after the perturbation"))
    for s in (5.0, 30.0, 65.0, 120.0):
        out.append(Criterion(f"settle-{s:g}s", s, None, f"error norm back below b within {s:g} "
                             "s of the perturbation, and staying there"))
    return tuple(out)


#: The criterion families scanned: a bound b over a window after the perturbation.
CRITERIA = _criteria()


def bound_interval(runs: Sequence[PerturbedRun], paper_fp: float, crit: Criterion, span: float,
                   delta: float) -> tuple[float, float]:
    """(L, U): bounds b in (L, U] make the largest tolerated FP lie in [FP - delta, FP + delta].

    L is the largest metric among scanned FP <= paper_fp - delta, U the smallest metric
    among scanned FP >= paper_fp + delta up to the first scanned one (the first-failure
    rule needs only that one to fail). Empty (L >= U) when no bound gives the value.
    """
    below = [crit.metric(r, span) for r in runs if r.fp <= paper_fp - delta + 1e-9]
    above = [r for r in runs if r.fp >= paper_fp + delta - 1e-9]
    lower = max(below, default=0.0)
    upper = crit.metric(min(above, key=lambda r: r.fp), span) if above else math.inf
    return lower, upper


def judge_criteria(scans: Mapping[str, Sequence[PerturbedRun]], *, span: float = _SPAN,
                   paper: Mapping[str, float] = PAPER_FP_TOLERATED) -> dict:
    """For every criterion: which bounds give each paper value, and whether one gives all.

    ``scans`` maps a row ("pd", ...) to its scan. Two resolutions: within 0.5 of the
    paper's value (it prints integers) and within 5 % of it.

    Returns
    -------
    dict
        ``{"criteria": [{name, words, rows: {row: {tolerance: [L, U]}}, common:
        {tolerance: [lo, hi] or None}}], "explained_by": [names with a common bound at
        0.5], "explained_within_5_percent_by": [...]}``
    """
    entries, exact, loose = [], [], []
    for crit in CRITERIA:
        rows, common = {}, {}
        for tol_name in ("0.5", "5%"):
            lo, hi = 0.0, math.inf
            for row, runs in scans.items():
                fp = paper[row]
                delta = 0.5 if tol_name == "0.5" else 0.05 * fp
                L, U = bound_interval(runs, fp, crit, span, delta)
                rows.setdefault(row, {})[tol_name] = [_num(L), _num(U)]
                lo, hi = max(lo, L), min(hi, U)
            common[tol_name] = [_num(lo), _num(hi)] if lo < hi else None
        entries.append({"name": crit.name, "words": crit.words, "rows": rows, "common": common})
        if common["0.5"]:
            exact.append(crit.name)
        if common["5%"]:
            loose.append(crit.name)
    return {"criteria": entries, "explained_by": exact, "explained_within_5_percent_by": loose}


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def scan_tasks(configs: Mapping[str, ForensicRun], *, quick: bool = False, t_perturb: float,
               t_end: float, prefix: str) -> list[FpScan]:
    """One scan per row, around that row's paper value (``configs`` maps row to its run)."""
    return [FpScan(f"{prefix}:{row}", cfg, scan_grid(PAPER_FP_TOLERATED[row], quick),
                   t_perturb, t_end) for row, cfg in configs.items()]


def scan_record(runs: Sequence[PerturbedRun], default: Criterion, bound: float,
                span: float) -> dict:
    """JSON-ready scan: per FP its status and peak error, and the largest FP our criterion takes."""
    peaks = [default.metric(r, span) for r in runs]
    passed = [r.fp for r, m in zip(runs, peaks) if m < bound]
    first_fail = next((r.fp for r, m in zip(runs, peaks) if not m < bound), None)
    tolerated = max((fp for fp in passed if first_fail is None or fp < first_fail), default=None)
    return {"fp": [r.fp for r in runs], "status": [r.status for r in runs],
            "t_fail": [r.t_fail for r in runs], "peak_error": [_num(m) for m in peaks],
            "largest_tolerated_at_default": tolerated, "default_bound": bound}
