"""What one ``reproduce`` computed: the record the pipeline fills and the report reads."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path

from scara_cosim.sim import RunResult
from scara_cosim.study import ControllerSpec, FpSearchResult
from scara_cosim.study.probe_runs import Probe

from scara_cosim.app.reproduction.uncertainty import UncertaintyStudy

__all__ = ["AnalysisResults", "ForensicsResults", "StudyResults"]


@dataclasses.dataclass(frozen=True)
class AnalysisResults:
    """What the linear analysis phase computed, as the report reads it.

    Attributes
    ----------
    poles : Mapping
        poles.json's content (:func:`scara_cosim.analysis.poles.survey.run_analysis`;
        the sampled analysis under "sampled"); empty when nothing was analysed.
    files : Mapping
        Name to path of the files it wrote.
    """

    poles: Mapping = dataclasses.field(default_factory=dict)
    files: Mapping[str, Path] = dataclasses.field(default_factory=dict)

    @property
    def check_steps(self) -> int:
        """Co-simulation steps of the runs that checked the sampled analysis's limits."""
        return (self.poles.get("sampled") or {}).get("check_steps", 0)


@dataclasses.dataclass(frozen=True)
class ForensicsResults:
    """What the forensics phase computed, as the report reads it.

    Attributes
    ----------
    data : Mapping
        forensics.json's content (:func:`scara_cosim.analysis.forensics.fit_all.run_forensics`);
        empty when no row of the paper was in the study.
    """

    data: Mapping = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True)
class StudyResults:
    """Everything one ``reproduce`` computed, for the report: assembled once, when every
    phase before the report has ended.

    Attributes
    ----------
    out : Path
        Output folder.
    quick : bool
        Tenfold shorter runs.
    specs : tuple of ControllerSpec
        The controllers, in report order.
    stepper : str
        Which step engine every run of the study asked for (scara_cosim.sim.steppers.STEPPERS).
    table1, experiment2 : dict
        Key to :class:`RunResult` of experiments 1 and 2.
    searches : dict
        Key to :class:`FpSearchResult`, for the searches that ended.
    failed_searches : dict
        Key to why its search did not end (:class:`~scara_cosim.study.FailedSearch`).
    probe_results : dict
        Probe key to ``(Probe, RunResult)``.
    uncertainty : UncertaintyStudy or None
        The uncertainty sweep (None when none of its controllers ran).
    analysis : AnalysisResults
        The linear and sampled analysis.
    forensics : ForensicsResults
        The hypotheses about the paper's rows.
    tuned : dict or None
        The tune.json of ``reproduce --tuned DIR``, with ``folder``: DIR (its figures).
    wall_time : float
        Seconds from the start to the end of the last phase before the report.
    steps : int
        Co-simulation steps simulated (snapshots counted once).
    files : dict
        Name to path of every file written.
    """

    out: Path
    quick: bool
    specs: tuple[ControllerSpec, ...]
    stepper: str = "auto"
    table1: dict[str, RunResult] = dataclasses.field(default_factory=dict)
    experiment2: dict[str, RunResult] = dataclasses.field(default_factory=dict)
    searches: dict[str, FpSearchResult] = dataclasses.field(default_factory=dict)
    failed_searches: dict[str, str] = dataclasses.field(default_factory=dict)
    probe_results: dict[str, tuple[Probe, RunResult]] = dataclasses.field(default_factory=dict)
    uncertainty: UncertaintyStudy | None = None
    analysis: AnalysisResults = AnalysisResults()
    forensics: ForensicsResults = ForensicsResults()
    tuned: dict | None = None
    wall_time: float = 0.0
    steps: int = 0
    files: dict[str, Path] = dataclasses.field(default_factory=dict)

    @property
    def labels(self) -> dict[str, str]:
        """Result key to the label tables and figures show."""
        return {s.key: s.label for s in self.specs}
