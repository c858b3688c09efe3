"""What one ``reproduce`` computed: the record the pipeline fills and the report reads."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from scara_cosim.sim import RunResult
from scara_cosim.study import ControllerSpec, FpSearchResult, Probe

from scara_cosim.app.reproduction.uncertainty import UncertaintyStudy

__all__ = ["StudyResults"]


@dataclasses.dataclass
class StudyResults:
    """Everything one ``reproduce`` computed, for the report.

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
    analysis : dict
        What :func:`scara_cosim.analysis.poles.survey.write_analysis` returned (poles.json content).
    forensics : dict
        The forensics.json content (:func:`scara_cosim.analysis.forensics.fit_all.run_forensics`).
    tuned : dict or None
        The tune.json of ``reproduce --tuned DIR``, with ``folder``: DIR (its figures).
    wall_time : float
        Seconds for the whole reproduction.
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
    analysis: dict = dataclasses.field(default_factory=dict)
    forensics: dict = dataclasses.field(default_factory=dict)
    tuned: dict | None = None
    wall_time: float = 0.0
    steps: int = 0
    files: dict[str, Path] = dataclasses.field(default_factory=dict)

    @property
    def labels(self) -> dict[str, str]:
        """Result key to the label tables and figures show."""
        return {s.key: s.label for s in self.specs}
