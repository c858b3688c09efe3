"""Plant adapter: the SR-800 FMU (FMI 2.0 or 3.0) behind fmpy, raw ctypes calls in the step loop."""

from __future__ import annotations

import atexit
import ctypes
import math
import shutil
from collections.abc import Mapping, Sequence
from functools import lru_cache
from pathlib import Path

import fmpy
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Real,
    fmi2ValueReference,
)
from fmpy.fmi2 import FMU2Model
from fmpy.fmi2 import calloc as _fmpy_calloc
from fmpy.fmi2 import free as _fmpy_free
from fmpy.fmi3 import FMU3Model, FMU3Slave, fmi3Boolean, fmi3Float64

from .fmu import fmu_path

__all__ = [
    "INPUT_NAMES",
    "OUTPUT_NAMES",
    "FMI_OK",
    "FMI_WARNING",
    "FMI_DISCARD",
    "FMI_ERROR",
    "PlantError",
    "Plant",
    "unpacked_fmu",
]

INPUT_NAMES = ("tau1", "tau2")
#: Output order of :attr:`Plant.buf_out`; the first four are the controller's ``y``.
OUTPUT_NAMES = ("q1", "q2", "qd1", "qd2", "x", "y")

FMI_OK, FMI_WARNING, FMI_DISCARD, FMI_ERROR = 0, 1, 2, 3
_LAST_SUCCESSFUL_TIME = 2  # fmi2StatusKind fmi2LastSuccessfulTime
_CLASSES = {(2, "cs"): FMU2Slave, (2, "me"): FMU2Model, (3, "cs"): FMU3Slave, (3, "me"): FMU3Model}
# fmpy's method for each thing the adapter does, by FMI version
_METHODS = {
    2: {"set": "setReal", "get": "getReal", "get_state": "getFMUstate",
        "set_state": "setFMUstate", "free_state": "freeFMUstate",
        "serialize": "serializeFMUstate", "deserialize": "deSerializeFMUstate",
        "derivatives": "getDerivatives", "discrete_states": "newDiscreteStates"},
    3: {"set": "setFloat64", "get": "getFloat64", "get_state": "getFMUState",
        "set_state": "setFMUState", "free_state": "freeFMUState",
        "serialize": "serializeFMUState", "deserialize": "deserializeFMUState",
        "derivatives": "getContinuousStateDerivatives",
        "discrete_states": "updateDiscreteStates"},
}


class PlantError(RuntimeError):
    """An FMI call failed outside the step loop (instantiation, initialisation, bad value)."""


def _cleanup(directory: str) -> None:
    shutil.rmtree(directory, ignore_errors=True)


@lru_cache(maxsize=4)
def _unpack(path: str, mtime: float):
    # mtime is part of the key so that a rebuilt FMU is extracted again.
    directory = fmpy.extract(path)
    atexit.register(_cleanup, directory)
    return directory, fmpy.read_model_description(path)


def unpacked_fmu(path: str | Path | None = None):
    """Extract the FMU once per process and read its model description.

    Parameters
    ----------
    path : str or Path, optional
        The FMU; :func:`scara_cosim.fmu.fmu_path` when omitted.

    Returns
    -------
    directory : str
        Folder the FMU was extracted to (removed at interpreter exit).
    model_description : fmpy.model_description.ModelDescription
    """
    path = Path(fmu_path() if path is None else path).resolve()
    return _unpack(str(path), path.stat().st_mtime)


class _FmuInstance:
    """What every instance of the FMU shares: extraction, value references, log, life cycle.

    ``interface`` is ``"cs"`` or ``"me"``; the FMU's FMI version (2.0 or 3.0) is read from
    its model description, and the calls that differ between versions go through
    :data:`_METHODS`.
    """

    def __init__(self, path, instance_name: str, interface: str) -> None:
        directory, md = unpacked_fmu(path)
        self.model_description = md
        self.fmi_version = int(md.fmiVersion.split(".")[0])
        if (self.fmi_version, interface) not in _CLASSES:
            raise PlantError(f"{path}: FMI {md.fmiVersion} is not supported (2.0 or 3.0)")
        self._methods = _METHODS[self.fmi_version]
        self._vrs = {v.name: v.valueReference for v in md.modelVariables}
        self.messages: list[str] = []
        self._fmu = _CLASSES[self.fmi_version, interface](
            guid=md.guid, unzipDirectory=directory,
            modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name)
        if self.fmi_version == 3:
            self._fmu.instantiate(loggingOn=False, logMessage=self._make_logger(3))
        else:
            self._callbacks = self._make_callbacks()
            self._fmu.instantiate(callbacks=self._callbacks, loggingOn=False)
        self._initialized = False

    def _call(self, what: str, *args):
        return getattr(self._fmu, self._methods[what])(*args)

    def _initialise(self, start_time: float) -> None:
        """Enter and exit initialisation mode at ``start_time`` (start values set before)."""
        if self.fmi_version == 3:
            self._fmu.enterInitializationMode(startTime=float(start_time))
        else:
            self._fmu.setupExperiment(startTime=float(start_time))
            self._fmu.enterInitializationMode()
        self._fmu.exitInitializationMode()

    def _make_logger(self, version: int):
        messages = self.messages
        labels = ("OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING")

        def record(status, category, message):
            label = labels[status] if 0 <= status < len(labels) else str(status)
            cat = category.decode("utf-8", "replace") if category else ""
            text = message.decode("utf-8", "replace") if message else ""
            if version == 3:  # FMI 3.0 escapes a literal '#' as '##' (#vr# names a variable)
                text = text.replace("##", "#")
            messages.append(f"[{label}] {cat}: {text}")

        if version == 3:
            return lambda env, status, category, message: record(status, category, message)
        return lambda env, instance, status, category, message: record(status, category, message)

    def _make_callbacks(self) -> fmi2CallbackFunctions:
        logger = self._make_logger(2)
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_fmpy_calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(_fmpy_free)
        # No fmpy.logging.addLoggerProxy here: it keeps one process-wide logger, so the
        # next instance anywhere would call this closure after it is gone. The FMU sends
        # finished text (with '%' doubled), which needs no formatting.
        self._logger_ref = logger  # keep the closure alive as long as the FMU
        return cb

    def value_reference(self, name: str) -> int:
        """Value reference of the variable ``name``.

        Raises
        ------
        KeyError
            If the model description has no such variable.
        """
        try:
            return self._vrs[name]
        except KeyError:
            raise KeyError(f"the FMU has no variable {name!r}") from None

    def _failure(self, text: str) -> str:
        tail = "; ".join(self.messages[-3:])
        return f"{text} ({tail})" if tail else text

    def last_message(self) -> str:
        """The FMU's latest log line, or "" when it has logged nothing."""
        return self.messages[-1] if self.messages else ""

    def close(self) -> None:
        """Terminate (when initialised) and free the instance; safe to call twice."""
        if self._fmu is None:
            return
        try:
            if self._initialized:
                self._fmu.terminate()
        except FMICallException:
            pass  # an instance in error state cannot terminate; freeing it still works
        self._fmu.freeInstance()
        self._fmu = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class Plant(_FmuInstance):
    """One instance of the SR-800 co-simulation FMU, FMI 2.0 or 3.0.

    The master drives the step loop through the raw attributes below; everything else
    goes through the methods. Value references are looked up by name in the model
    description.

    Parameters
    ----------
    path : str or Path, optional
        The FMU; :func:`scara_cosim.fmu.fmu_path` when omitted.
    instance_name : str
        FMI instance name (appears in the FMU's log lines).

    Attributes
    ----------
    vr_in, vr_out : ctypes arrays of fmi2ValueReference
        References of :data:`INPUT_NAMES` and :data:`OUTPUT_NAMES`.
    buf_in, buf_out : ctypes arrays of fmi2Real
        Value buffers of length 2 and 6; ``buf_out[0:4]`` is ``[q1, q2, qd1, qd2]``.
    set_real, do_step, get_real : callables
        ``set_real(component, vr, n, values)``, ``do_step(component, t, h, no_set_prior)``,
        ``get_real(component, vr, n, values)``: the FMI 2.0 functions ``fmi2SetReal``,
        ``fmi2DoStep``, ``fmi2GetReal`` as ctypes function pointers, or for an FMI 3.0 FMU
        the same calls onto ``fmi3SetFloat64``, ``fmi3DoStep``, ``fmi3GetFloat64``. They
        return the status as an int and never raise.
    component : ctypes pointer
        The instance to pass as first argument.
    fmi_names : dict
        The C names of those three functions (``"set"``, ``"step"``, ``"get"``), for
        messages.
    messages : list of str
        Log lines the FMU sent, as ``"[STATUS] category: message"``.
    """

    def __init__(self, path: str | Path | None = None, instance_name: str = "scara") -> None:
        super().__init__(path, instance_name, "cs")
        self.vr_in = self._vr_array(INPUT_NAMES)
        self.vr_out = self._vr_array(OUTPUT_NAMES)
        self.buf_in = (fmi2Real * len(INPUT_NAMES))()
        self.buf_out = (fmi2Real * len(OUTPUT_NAMES))()
        self.component = self._fmu.component
        self.fmi_names = ({"set": "fmi3SetFloat64", "step": "fmi3DoStep", "get": "fmi3GetFloat64"}
                          if self.fmi_version == 3 else
                          {"set": "fmi2SetReal", "step": "fmi2DoStep", "get": "fmi2GetReal"})
        if self.fmi_version == 3:
            self._bind_fmi3()
        else:
            raw = getattr(self._fmu, "_functions", {})
            # fmpy's methods wrap each ctypes call in Python and raise on bad status; the
            # bare function pointers cost a third as much and hand the status back instead.
            self.set_real = raw.get("fmi2SetReal", self._fmu.fmi2SetReal)
            self.do_step = raw.get("fmi2DoStep", self._fmu.fmi2DoStep)
            self.get_real = raw.get("fmi2GetReal", self._fmu.fmi2GetReal)

    def _bind_fmi3(self) -> None:
        """FMI 3.0's calls in the FMI 2.0 shapes the step loop uses: nValues = n, and
        fmi3DoStep's outputs kept here (its last successful time replaces the status query)."""
        raw = getattr(self._fmu, "_functions", {})
        set64 = raw.get("fmi3SetFloat64", self._fmu.fmi3SetFloat64)
        get64 = raw.get("fmi3GetFloat64", self._fmu.fmi3GetFloat64)
        step = raw.get("fmi3DoStep", self._fmu.fmi3DoStep)
        self._last_time = fmi3Float64(0.0)
        outputs = [ctypes.byref(fmi3Boolean()) for _ in range(3)]
        outputs.append(ctypes.byref(self._last_time))
        self.set_real = lambda c, vr, n, values: set64(c, vr, n, values, n)
        self.get_real = lambda c, vr, n, values: get64(c, vr, n, values, n)
        self.do_step = lambda c, t, h, no_set_prior: step(c, t, h, no_set_prior, *outputs)

    # -- construction helpers ---------------------------------------------------------

    def _vr_array(self, names: Sequence[str]):
        return (fmi2ValueReference * len(names))(*(self.value_reference(n) for n in names))

    # -- life cycle ---------------------------------------------------------------------

    def initialize(self, q0: Sequence[float] = (0.0, 0.0), qd0: Sequence[float] = (0.0, 0.0),
                   fp: float = 1.0, t_perturb: float = 0.0, start_time: float = 0.0,
                   overrides: Mapping[str, float] | None = None) -> None:
        """Set start values and run setup / enter / exit initialisation.

        Parameters
        ----------
        q0, qd0 : sequence of 2 floats
            Initial joint angles (rad) and velocities (rad/s); the experiments start at rest at 0.
        fp, t_perturb : float
            Inertia factor and the time from which it acts.
        start_time : float
            Start of the experiment in s.
        overrides : mapping, optional
            Further parameter start values by name (e.g. ``{"fc1": 0.0}``).

        Raises
        ------
        PlantError
            If the FMU rejects a value (the message carries its log lines).
        """
        if self._initialized:
            self.reset()
        values = {"q1": q0[0], "q2": q0[1], "qd1": qd0[0], "qd2": qd0[1],
                  "FP": fp, "t_perturb": t_perturb}
        values.update(overrides or {})
        self.set_values(values)
        try:
            self._initialise(start_time)
        except FMICallException as exc:
            raise PlantError(self._failure(f"initialisation failed: {exc}")) from None
        self._initialized = True

    def reset(self) -> None:
        """Return the instance to the state just after instantiation (fmi2Reset, fmi3Reset)."""
        self._fmu.reset()
        self._initialized = False

    # -- values -----------------------------------------------------------------------

    def set_values(self, values: Mapping[str, float]) -> None:
        """Set real variables by name.

        Raises
        ------
        PlantError
            On a non-finite value or one the FMU rejects, naming the variable.
        """
        for name, value in values.items():
            value = float(value)
            if not math.isfinite(value):
                raise PlantError(f"{name}={value!r} is not finite")
            try:
                self._call("set", [self.value_reference(name)], [value])
            except FMICallException:
                raise PlantError(self._failure(f"the FMU rejected {name}={value!r}")) from None

    def get_values(self, names: Sequence[str]) -> list[float]:
        """Current values of the real variables ``names``."""
        return self._call("get", [self.value_reference(n) for n in names])

    def last_successful_time(self) -> float:
        """How far a failed step got: ``fmi2GetRealStatus(fmi2LastSuccessfulTime)``, or the
        time the latest ``fmi3DoStep`` of :attr:`do_step` reported (FMI 3.0 leaves the
        instance at the step's start after a discard)."""
        if self.fmi_version == 3:
            return self._last_time.value
        return self._fmu.getRealStatus(_LAST_SUCCESSFUL_TIME)

    # -- FMU state ----------------------------------------------------------------------

    def get_state(self):
        """Snapshot of the FMU's complete state (fmi2GetFMUstate); free it with free_state."""
        return self._call("get_state")

    def set_state(self, state) -> None:
        """Restore a snapshot taken by :meth:`get_state` or :meth:`deserialize`."""
        self._call("set_state", state)

    def free_state(self, state) -> None:
        """Release a snapshot."""
        self._call("free_state", state)

    def serialize(self, state) -> bytes:
        """Serialise a snapshot to bytes (e.g. to send it to another process)."""
        return self._call("serialize", state)

    def deserialize(self, data: bytes):
        """Turn bytes from :meth:`serialize` back into a snapshot of this FMU."""
        return self._call("deserialize", data)
