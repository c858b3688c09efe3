"""Test helpers that drive the built FMU directly under fmpy (co-simulation and model exchange)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from functools import lru_cache

import numpy as np
from fmpy import extract, read_model_description
from fmpy import calloc, free
from fmpy.fmi2 import FMU2Model, FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE

__all__ = ["FmuFiles", "open_fmu", "Recorder", "instantiate", "run_cosim", "STATE_NAMES"]

STATE_NAMES = ("q1", "q2", "qd1", "qd2")


class FmuFiles:
    """The extracted FMU and its model description, with value references by name."""

    def __init__(self, path):
        self.path = str(path)
        self.unzipdir = extract(self.path)
        self.md = read_model_description(self.path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.variables = {v.name: v for v in self.md.modelVariables}


@lru_cache(maxsize=4)
def open_fmu(path) -> FmuFiles:
    """Extract ``path`` once per test session."""
    return FmuFiles(path)


class Recorder:
    """A logger callback that keeps every message the FMU sends (status, category, text)."""

    def __init__(self):
        self.messages: list[tuple[int, str, str]] = []

        def log(env, instance, status, category, message):
            text = message.decode() if message else ""
            self.messages.append((status, (category or b"").decode(), text))

        self._logger = fmi2CallbackLoggerTYPE(log)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        # No fmpy.logging.addLoggerProxy: it keeps one process-wide logger, so a later
        # instance would call this callback after it is gone. The FMU sends finished text.

    def text(self) -> str:
        return "\n".join(m[2] for m in self.messages)


def instantiate(files: FmuFiles, kind: str = "cs", start_values: Mapping[str, float] | None = None,
                recorder: Recorder | None = None, name: str = "instance", initialize: bool = True,
                start_time: float = 0.0):
    """Instantiate the FMU as co-simulation (``"cs"``) or model exchange (``"me"``)."""
    cls = FMU2Slave if kind == "cs" else FMU2Model
    fmu = cls(guid=files.md.guid, unzipDirectory=files.unzipdir,
              modelIdentifier=files.md.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate(callbacks=recorder.callbacks if recorder else None)
    if start_values:
        fmu.setReal([files.vr[k] for k in start_values], [float(v) for v in start_values.values()])
    if initialize:
        fmu.setupExperiment(startTime=start_time)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
    return fmu


TorqueFn = Callable[[float], Sequence[float]]


def run_cosim(files: FmuFiles, torque_fn: TorqueFn, times: Sequence[float],
              start_values: Mapping[str, float] | None = None, fmu=None) -> np.ndarray:
    """Step the FMU through the communication points ``times`` with ZOH torques.

    Returns the states (q1, q2, qd1, qd2) at every point of ``times``, shape (N, 4).
    """
    own = fmu is None
    if own:
        fmu = instantiate(files, "cs", start_values)
    tau_vr = [files.vr["tau1"], files.vr["tau2"]]
    state_vr = [files.vr[n] for n in STATE_NAMES]
    out = np.empty((len(times), 4))
    out[0] = fmu.getReal(state_vr)
    for k in range(len(times) - 1):
        fmu.setReal(tau_vr, list(torque_fn(times[k])))
        fmu.doStep(currentCommunicationPoint=times[k],
                   communicationStepSize=times[k + 1] - times[k])
        out[k + 1] = fmu.getReal(state_vr)
    if own:
        fmu.terminate()
        fmu.freeInstance()
    return out
