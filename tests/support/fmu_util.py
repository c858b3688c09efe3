"""Test helpers that drive the built FMUs (FMI 2.0 or 3.0) directly under fmpy, CS and ME."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from ctypes import byref
from functools import lru_cache

import numpy as np
from fmpy import extract, read_model_description
from fmpy import calloc, free
from fmpy.fmi2 import FMU2Model, FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE
from fmpy.fmi2 import fmi2LastSuccessfulTime
from fmpy.fmi3 import FMU3Model, FMU3Slave, fmi3Boolean, fmi3Float64

__all__ = ["FmuFiles", "open_fmu", "Recorder", "Fmi3AsFmi2", "expect_no_instance", "instantiate",
           "free_instance", "run_cosim", "STATE_NAMES"]

STATE_NAMES = ("q1", "q2", "qd1", "qd2")
# The FMI 3.0 function that does what an FMI 2.0 one does, where the name is not just
# fmi2 -> fmi3 (log lines name the function called).
_FMI3_NAMES = {
    "fmi2SetReal": "fmi3SetFloat64", "fmi2GetReal": "fmi3GetFloat64",
    "fmi2NewDiscreteStates": "fmi3UpdateDiscreteStates",
    "fmi2GetDerivatives": "fmi3GetContinuousStateDerivatives",
    "fmi2GetFMUstate": "fmi3GetFMUState", "fmi2SetFMUstate": "fmi3SetFMUState",
    "fmi2FreeFMUstate": "fmi3FreeFMUState",
    "fmi2SerializeFMUstate": "fmi3SerializeFMUState",
    "fmi2DeSerializeFMUstate": "fmi3DeserializeFMUState",
    "fmi2SetupExperiment": "fmi3EnterInitializationMode",
}


class FmuFiles:
    """The extracted FMU and its model description, with value references by name."""

    def __init__(self, path):
        self.path = str(path)
        self.unzipdir = extract(self.path)
        self.md = read_model_description(self.path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.version = int(self.md.fmiVersion.split(".")[0])

    def fn(self, fmi2_name: str) -> str:
        """The C function of this FMU's FMI version that does what ``fmi2_name`` does."""
        if self.version == 2:
            return fmi2_name
        return _FMI3_NAMES.get(fmi2_name, fmi2_name.replace("fmi2", "fmi3", 1))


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

        def log3(env, status, category, message):
            # FMI 3.0 escapes a literal '#' as '##' (#vr# names a variable)
            text = message.decode().replace("##", "#") if message else ""
            self.messages.append((status, (category or b"").decode(), text))

        self.log_message = log3  # fmpy's FMI 3.0 instantiate wraps it in its callback type
        self._logger = fmi2CallbackLoggerTYPE(log)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        # No fmpy.logging.addLoggerProxy: it keeps one process-wide logger, so a later
        # instance would call this callback after it is gone. The FMU sends finished text.

    def text(self) -> str:
        return "\n".join(m[2] for m in self.messages)


class Fmi3AsFmi2:
    """An fmpy FMI 3.0 instance behind the FMI 2.0-style calls the tests make, so that one
    test body covers both FMUs.

    Only names and argument shapes are translated; what the versions do differently
    (function names in log lines: :meth:`FmuFiles.fn`; a discarded step leaves the FMI 3.0
    instance as it was) the tests ask of :attr:`FmuFiles.version`.  FMI 3.0 has no status
    query: the last successful time is the one the latest ``fmi3DoStep`` reported.
    """

    def __init__(self, fmu):
        self._fmu = fmu
        self._experiment = {"tolerance": None, "startTime": 0.0, "stopTime": None}
        self._last_time = 0.0

    def __getattr__(self, name):
        return getattr(self._fmu, name)

    def setReal(self, vr, values):
        return self._fmu.setFloat64(vr, values)

    def getReal(self, vr):
        return self._fmu.getFloat64(vr)

    def fmi2SetReal(self, component, vr, n, values):
        return self._fmu.fmi3SetFloat64(component, vr, n, values, n)

    def fmi2GetReal(self, component, vr, n, values):
        return self._fmu.fmi3GetFloat64(component, vr, n, values, n)

    def fmi2FreeInstance(self, component):
        return self._fmu.fmi3FreeInstance(component)

    def setupExperiment(self, tolerance=None, startTime=0.0, stopTime=None):
        # FMI 3.0 passes these to fmi3EnterInitializationMode
        self._experiment = {"tolerance": tolerance, "startTime": startTime,
                            "stopTime": stopTime}

    def enterInitializationMode(self):
        self._last_time = self._experiment["startTime"]
        return self._fmu.enterInitializationMode(**self._experiment)

    def doStep(self, currentCommunicationPoint, communicationStepSize,
               noSetFMUStatePriorToCurrentPoint=True):
        flags = [fmi3Boolean() for _ in range(3)]
        last = fmi3Float64(self._last_time)
        try:
            return self._fmu.fmi3DoStep(self._fmu.component, currentCommunicationPoint,
                                        communicationStepSize, noSetFMUStatePriorToCurrentPoint,
                                        *(byref(f) for f in flags), byref(last))
        finally:
            self._last_time = last.value

    def getRealStatus(self, kind):
        if kind != fmi2LastSuccessfulTime:
            raise ValueError(f"FMI 3.0 has no status kind {kind}")
        return self._last_time

    def newDiscreteStates(self):
        return self._fmu.updateDiscreteStates()

    def getDerivatives(self, derivatives, n):
        return self._fmu.getContinuousStateDerivatives(derivatives, n)

    def getFMUstate(self):
        return self._fmu.getFMUState()

    def setFMUstate(self, state):
        return self._fmu.setFMUState(state)

    def freeFMUstate(self, state):
        return self._fmu.freeFMUState(state)

    def serializeFMUstate(self, state):
        return self._fmu.serializeFMUState(state)

    def deSerializeFMUstate(self, data):
        return self._fmu.deserializeFMUState(data)


def expect_no_instance(instantiate: Callable[[], object]) -> None:
    """Call fmpy's ``instantiate``, which must fail as fmpy reports a NULL instance.

    fmpy raises its own bare ``Exception("Failed to instantiate ...")`` then; any other
    error (a typo in the test, a crash in the wrapper) propagates, so this is no catch-all.
    """
    try:
        instantiate()
    except Exception as exc:
        if type(exc) is not Exception or not str(exc).startswith("Failed to instantiate"):
            raise
        return
    raise AssertionError("the FMU returned an instance")


def instantiate(files: FmuFiles, kind: str = "cs", start_values: Mapping[str, float] | None = None,
                recorder: Recorder | None = None, name: str = "instance", initialize: bool = True,
                start_time: float = 0.0):
    """Instantiate the FMU as co-simulation (``"cs"``) or model exchange (``"me"``).

    An FMI 3.0 FMU comes back wrapped in :class:`Fmi3AsFmi2`.
    """
    classes = {(2, "cs"): FMU2Slave, (2, "me"): FMU2Model,
               (3, "cs"): FMU3Slave, (3, "me"): FMU3Model}
    fmu = classes[files.version, kind](
        guid=files.md.guid, unzipDirectory=files.unzipdir,
        modelIdentifier=files.md.coSimulation.modelIdentifier, instanceName=name)
    if files.version == 3:
        fmu.instantiate(logMessage=recorder.log_message if recorder else None)
        fmu = Fmi3AsFmi2(fmu)
    else:
        fmu.instantiate(callbacks=recorder.callbacks if recorder else None)
    if start_values:
        fmu.setReal([files.vr[k] for k in start_values], [float(v) for v in start_values.values()])
    if initialize:
        fmu.setupExperiment(startTime=start_time)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
    return fmu


def free_instance(fmu) -> None:
    """Free the instance only: fmpy's freeInstance() also unloads the library, which a
    process that instantiates again must not do."""
    fmu.fmi2FreeInstance(fmu.component)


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
