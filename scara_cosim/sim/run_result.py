"""What a run leaves: its result (status, log, indexes, how it was coupled) and a master's snapshot."""

from __future__ import annotations

import dataclasses

import numpy as np

from scara_cosim.fmi import Coupling

from .metrics import TrackingMetrics
from .signal_log import SignalLog

__all__ = ["RunResult", "Snapshot"]


@dataclasses.dataclass(frozen=True)
class RunResult:
    """Outcome of one run.

    Attributes
    ----------
    controller : str
        The controller's ``name`` (the study records the registry name or import path
        the run was given).
    t_end, dt : float
        Requested length and communication step, in s.
    status : str
        "ok", "diverged" (the plant or the loop stopped it), or "error" (the
        controller's own code raised; ``reason`` names the exception).
    t_fail : float or None
        Time the run failed (the FMU's last successful time for a failed step).
    reason : str
        Why it failed, "" when ok.
    log : SignalLog
        Signals up to the last complete sample.
    metrics : TrackingMetrics or None
        Indexes of the logged part; None when fewer than 2 samples were logged.
    fp, t_perturb : float
        Plant perturbation of the run.
    wall_time : float
        Seconds the run took.
    stepper : str
        Which step engine made the steps: "compiled" or "python" (the key ``loop`` of
        :meth:`to_dict`, as result files have it).
    coupling : Coupling or str
        :class:`~scara_cosim.fmi.coupling.Coupling`: "direct" (the torque computed at
        t_k acts from t_k) or "one-step delay" (from t_k+1); for a controller FMU whose
        torques differ, what each has.
    raised_at, trace : str
        For a controller that raised: where in its code (``"my_ctrl.py:12 in torque"``)
        and the whole traceback, for the command line's one line and ``--debug``; ""
        otherwise. Neither is in :meth:`to_dict` nor compared.
    """

    controller: str
    t_end: float
    dt: float
    status: str
    t_fail: float | None
    reason: str
    log: SignalLog
    metrics: TrackingMetrics | None
    fp: float = 1.0
    t_perturb: float = 0.0
    wall_time: float = 0.0
    stepper: str = "python"
    coupling: Coupling | str = Coupling.DIRECT
    raised_at: str = dataclasses.field(default="", compare=False, repr=False)
    trace: str = dataclasses.field(default="", compare=False, repr=False)

    @property
    def ok(self) -> bool:
        """True when the run completed."""
        return self.status == "ok"

    def to_dict(self) -> dict:
        """Run-result mapping (docs/result-files.md): controller, t_end, dt, status, ise, ..."""
        out = {"controller": self.controller, "t_end": self.t_end, "dt": self.dt,
               "status": self.status, "fp": self.fp, "t_perturb": self.t_perturb}
        if self.t_fail is not None:
            out["t_fail"] = self.t_fail
            out["reason"] = self.reason
        if self.metrics is not None:
            out.update(self.metrics.to_dict())
        else:
            out["ise"] = {"x": None, "y": None}
            out["itse"] = {"x": None, "y": None}
        out["wall_time"] = self.wall_time
        out["loop"] = self.stepper  # the result files' key
        out["coupling"] = str(self.coupling)
        return out


@dataclasses.dataclass(frozen=True)
class Snapshot:
    """State of a :class:`Master` at communication point k (steps 0..k-1 done).

    Attributes
    ----------
    k : int
        Index of the next sample to read.
    fmu_state : object
        The plant's FMU state (owned by the plant; freed by :meth:`Master.free`).
    xc : tuple of float
        Controller state.
    outputs, torque : ndarray
        Copies of the log rows 0..k-1.
    held : tuple of 2 float
        The torque a one-step delay holds for the next step.
    controller_state : object
        A controller FMU's state (None for a Python controller).
    """

    k: int
    fmu_state: object
    xc: tuple[float, ...]
    outputs: np.ndarray
    torque: np.ndarray
    held: tuple[float, float] = (0.0, 0.0)
    controller_state: object = None
