"""The result types ``load_results`` returns: runs, FP searches, the analysis, a sweep, a tuning, a folder."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

__all__ = ["ResultsError", "Run", "FpSearch", "Analysis", "SweepResults", "TunedController",
           "Tuning", "Results", "INDEXES"]

#: The indexes of a run result that ``Run.index`` reads and ``compare`` compares, as
#: (key in the run result, its component or None): every index a run result has.
INDEXES = (("ise", "x"), ("ise", "y"), ("itse", "x"), ("itse", "y"), ("iae", "x"),
           ("iae", "y"), ("itae", "x"), ("itae", "y"), ("peak", "x"), ("peak", "y"),
           ("rms", "x"), ("rms", "y"), ("peak_norm", None), ("effort", "tau1"),
           ("effort", "tau2"), ("torque_tv", "tau1"), ("torque_tv", "tau2"))


class ResultsError(ValueError):
    """A folder or file that is no result of scara-cosim, or a damaged one; the message
    names the file and what is wrong with it."""


# eq=False: the DataFrames they hold have no truth value, so no field-wise ==.
@dataclasses.dataclass(frozen=True, eq=False)
class Run:
    """One run read back from a run result (docs/result-files.md#run-result).

    Attributes
    ----------
    key : str
        Its key in the file (the study key, the probe key; a ``run --json`` file: its
        controller).
    experiment : str
        What the run belongs to: "experiment 1", "experiment 2", "probe" or "run".
    controller : str
        The law's registry name, import path or controller FMU path.
    gains : mapping
        Gain name to value (a pair as a tuple), as the file records them; empty in files
        written before the key ``gains``.
    plant : mapping
        ``fp``, ``t_perturb`` and the FMU parameters the run changed (``run --plant``, a
        probe's), name to value.
    status, reason : str
        "ok", "diverged" or "error", and why ("" for ok).
    t_fail : float or None
        When it stopped, s.
    t_end, dt : float
        Requested length and step, s.
    indexes : mapping
        Index (``ise``, ``itse``, ``iae``, ...) to its components ({"x", "y"} or {"tau1",
        "tau2"}), or to a number (``peak_norm``); None for a missing value.
    log : pandas.DataFrame or None
        The signal log (docs/result-files.md#signal-logs-csv) when a CSV was written
        beside the file, else None.
    data : mapping
        The entry as written, every key.
    """

    key: str
    experiment: str
    controller: str
    gains: Mapping[str, Any]
    plant: Mapping[str, float]
    status: str
    reason: str
    t_fail: float | None
    t_end: float
    dt: float
    indexes: Mapping[str, Any]
    log: Any
    data: Mapping[str, Any]

    def index(self, name: str, component: str | None = None) -> float | None:
        """One index, e.g. ``run.index("ise", "x")``; None when the run has none."""
        value = self.indexes.get(name)
        if component is None or value is None:
            return value if not isinstance(value, Mapping) else None
        return value.get(component)


@dataclasses.dataclass(frozen=True, eq=False)
class FpSearch:
    """One controller's FP search of robustness.json (docs/result-files.md#robustnessjson).

    Attributes
    ----------
    key, controller, status : str
        Study key, law, and "ok" or "error" (the search did not end).
    fp_tolerated, fp_failed, paper_fp : float or None
        The bracket found and the paper's value.
    gains : mapping
        As in :class:`Run`.
    evaluations : pandas.DataFrame
        Every candidate in the order run: ``fp``, ``tolerated``, ``why``, ``status``,
        ``t_fail``, ``max_error``.
    data : mapping
        The entry as written.
    """

    key: str
    controller: str
    status: str
    fp_tolerated: float | None
    fp_failed: float | None
    paper_fp: float | None
    gains: Mapping[str, Any]
    evaluations: Any
    data: Mapping[str, Any]


@dataclasses.dataclass(frozen=True, eq=False)
class Analysis:
    """The linear and sampled-data analysis: poles.json and sampled.json.

    Attributes
    ----------
    surface : mapping
        The SMCD's sliding surfaces ("paper", "designed").
    nominal_poles : mapping
        Controller key to its frozen-time poles (complex, per linearisation point).
    fp_table : pandas.DataFrame
        One row per controller: the linear FP limit beside the time domain's.
    limit_table : pandas.DataFrame or None
        sampled.json's row per controller (predicted and checked limits); None without it.
    poles, sampled : mapping
        The files as written (``sampled`` empty without sampled.json).
    """

    surface: Mapping[str, Any]
    nominal_poles: Mapping[str, tuple]
    fp_table: Any
    limit_table: Any
    poles: Mapping[str, Any]
    sampled: Mapping[str, Any]


@dataclasses.dataclass(frozen=True, eq=False)
class SweepResults:
    """A sweep folder (docs/result-files.md#sweep-folders).

    Attributes
    ----------
    path : Path
        The folder.
    name : str
        The spec's name.
    rows : pandas.DataFrame
        One row per run, in run order.
    summary : mapping
        summary.json (empty when the sweep has none yet).
    manifest : mapping
        sweep.json.
    """

    path: Path
    name: str
    rows: Any
    summary: Mapping[str, Any]
    manifest: Mapping[str, Any]


@dataclasses.dataclass(frozen=True, eq=False)
class TunedController:
    """One controller of tune.json (docs/result-files.md#tunejson).

    Attributes
    ----------
    key : str
        Study key.
    trials : pandas.DataFrame
        One row per trial: ``number``, ``value``, ``status``, ``feasible``,
        ``robustness``, ``success``, ``ise``, ``itse`` and one column per tuned gain
        (``kp``, or ``kp_1`` and ``kp_2`` for a pair).
    best : mapping or None
        The best feasible trial: ``number``, ``gains``, ``value``, ``fp_tolerated``.
    pareto : tuple of int
        Numbers of the Pareto-optimal trials.
    paper : mapping or None
        The untuned gains through the same evaluation.
    """

    key: str
    trials: Any
    best: Mapping[str, Any] | None
    pareto: tuple[int, ...]
    paper: Mapping[str, Any] | None


@dataclasses.dataclass(frozen=True, eq=False)
class Tuning:
    """tune.json: the spec's name, objective, budget and each controller's trials."""

    name: str
    objective: str
    budget: int
    controllers: Mapping[str, TunedController]
    data: Mapping[str, Any]


@dataclasses.dataclass(frozen=True, eq=False)
class Results:
    """Everything one result folder (or one run JSON) holds, read back.

    Attributes
    ----------
    path : Path
        The folder or file read.
    kind : str
        "reproduce", "experiment", "robustness", "analyse", "sweep", "tune" or "run"
        (one run JSON): what wrote it.
    experiment1, experiment2, probes, runs : mapping of str to Run
        table1.json, experiment2.json, probes.json and a ``run --json`` file, by key
        (empty when the folder has none).
    searches : mapping of str to FpSearch
        robustness.json by key.
    analysis : Analysis or None
        poles.json and sampled.json.
    sweep : SweepResults or None
        A sweep folder's table, or a reproduction's uncertainty study.
    tuning : Tuning or None
        tune.json.
    forensics : mapping or None
        forensics.json as written.
    """

    path: Path
    kind: str
    experiment1: Mapping[str, Run] = dataclasses.field(default_factory=dict)
    experiment2: Mapping[str, Run] = dataclasses.field(default_factory=dict)
    probes: Mapping[str, Run] = dataclasses.field(default_factory=dict)
    runs: Mapping[str, Run] = dataclasses.field(default_factory=dict)
    searches: Mapping[str, FpSearch] = dataclasses.field(default_factory=dict)
    analysis: Analysis | None = None
    sweep: SweepResults | None = None
    tuning: Tuning | None = None
    forensics: Mapping[str, Any] | None = None

    def run_groups(self) -> dict[str, Mapping[str, Run]]:
        """The runs by what they belong to ("experiment 1", ...), the groups it has only."""
        groups = {"experiment 1": self.experiment1, "experiment 2": self.experiment2,
                  "probe": self.probes, "run": self.runs}
        return {name: runs for name, runs in groups.items() if runs}
