"""What every instance of the SR-800 FMU (FMI 2.0 or 3.0) shares: extraction, value references, log."""

from __future__ import annotations

import atexit
import ctypes
import enum
import itertools
import os
import shutil
import threading
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path

import fmpy
from fmpy import calloc as _fmpy_calloc
from fmpy import free as _fmpy_free
from fmpy.fmi1 import FMICallException, printLogMessage
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi3 import FMU3Model, FMU3Slave

from .build import resolve_fmu

__all__ = ["FmiStatus", "PlantError", "FmuInstance", "unpacked_fmu"]


class FmiStatus(enum.IntEnum):
    """The status codes the FMU's functions return (fmi2Status and fmi3Status share them)."""

    OK = 0
    WARNING = 1
    DISCARD = 2
    ERROR = 3
    FATAL = 4
    PENDING = 5


class PlantError(RuntimeError):
    """An FMI call failed outside the step loop (instantiation, initialisation, bad value)."""


_CLASSES = {(2, "cs"): FMU2Slave, (2, "me"): FMU2Model, (3, "cs"): FMU3Slave, (3, "me"): FMU3Model}
# What the adapters do, by FMI version: (fmpy's method, the C function, for messages).
_METHODS = {
    2: {"set": ("setReal", "fmi2SetReal"), "get": ("getReal", "fmi2GetReal"),
        "step": ("doStep", "fmi2DoStep"), "reset": ("reset", "fmi2Reset"),
        "get_state": ("getFMUstate", "fmi2GetFMUstate"),
        "set_state": ("setFMUstate", "fmi2SetFMUstate"),
        "free_state": ("freeFMUstate", "fmi2FreeFMUstate"),
        "serialize": ("serializeFMUstate", "fmi2SerializeFMUstate"),
        "deserialize": ("deSerializeFMUstate", "fmi2DeSerializeFMUstate"),
        "derivatives": ("getDerivatives", "fmi2GetDerivatives"),
        "discrete_states": ("newDiscreteStates", "fmi2NewDiscreteStates")},
    3: {"set": ("setFloat64", "fmi3SetFloat64"), "get": ("getFloat64", "fmi3GetFloat64"),
        "step": ("doStep", "fmi3DoStep"), "reset": ("reset", "fmi3Reset"),
        "get_state": ("getFMUState", "fmi3GetFMUState"),
        "set_state": ("setFMUState", "fmi3SetFMUState"),
        "free_state": ("freeFMUState", "fmi3FreeFMUState"),
        "serialize": ("serializeFMUState", "fmi3SerializeFMUState"),
        "deserialize": ("deserializeFMUState", "fmi3DeserializeFMUState"),
        "derivatives": ("getContinuousStateDerivatives", "fmi3GetContinuousStateDerivatives"),
        "discrete_states": ("updateDiscreteStates", "fmi3UpdateDiscreteStates")},
}
# Where each version keeps the binary for this platform (FMI 3.0 names it arch-os).
_PLATFORM_FOLDERS = {2: fmpy.platform, 3: fmpy.platform_tuple}
# fmpy changes the process's working directory while it loads an FMU's library and then
# changes it back to what it saw before. Two threads loading at once can leave the
# process in an FMU's temporary folder, so loads take turns. (Paths written while a load
# is under way must be absolute anyway: the CLI and the writers resolve them.)
_LOADING = threading.Lock()


def _cleanup(directory: str) -> None:
    shutil.rmtree(directory, ignore_errors=True)


# FMI 2.0's logger is variadic: the message is a printf format and its arguments follow
# (section 2.1.5). A ctypes callback cannot read them, so fmpy's C proxy formats the
# message and calls one Python logger, the same for the whole process (it keeps a single
# pointer). That logger is this module's, for ever; it finds the instance that logs by
# the componentEnvironment each instance is given, and passes any other FMU's message
# (fmpy's default callbacks) to fmpy's printer as before.
_SINKS: dict[int, Callable[[int, bytes, bytes], None]] = {}
_KEYS = itertools.count(1)


def _dispatch(environment, instance_name, status, category, message) -> None:
    sink = _SINKS.get(environment or 0)
    if sink is None:
        printLogMessage(environment, instance_name, status, category, message or b"")
    else:
        sink(status, category, message)


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch)


def _format_through_proxy(callbacks: fmi2CallbackFunctions) -> None:
    """Route ``callbacks``' logger through fmpy's formatting proxy, when it loads."""
    try:
        from fmpy.logging import addLoggerProxy
    except Exception:  # no proxy library for this platform: the text goes in unformatted
        return
    addLoggerProxy(ctypes.byref(callbacks))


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
        The FMU; :func:`scara_cosim.fmi.build.fmu_path` when omitted.

    Returns
    -------
    directory : str
        Folder the FMU was extracted to (removed at interpreter exit).
    model_description : fmpy.model_description.ModelDescription
    """
    path = resolve_fmu(path).resolve()
    return _unpack(str(path), path.stat().st_mtime)


class FmuInstance:
    """One instance of the FMU behind fmpy: extraction, value references, log, life cycle.

    The FMU may be of FMI 2.0 or 3.0 (read from its model description); the calls that
    differ between the versions go through :meth:`_fmi` and :meth:`_initialise`.

    Parameters
    ----------
    path : str or Path, optional
        The FMU; :func:`scara_cosim.fmi.build.fmu_path` when omitted.
    instance_name : str
        FMI instance name (appears in the FMU's log lines).
    interface : str
        ``"cs"`` (co-simulation) or ``"me"`` (model exchange).

    Attributes
    ----------
    model_description : fmpy.model_description.ModelDescription
    fmi_version : int
        2 or 3.
    messages : list of str
        Log lines the FMU sent, as ``"[STATUS] category: message"``.
    library_path : str
        The FMU's shared library in the extracted folder.

    Raises
    ------
    PlantError
        If the FMU is of another FMI version.
    """

    #: What a failed call outside the step loop raises (a subclass may raise its own).
    error: type[Exception] = PlantError

    def __init__(self, path, instance_name: str, interface: str) -> None:
        directory, md = unpacked_fmu(path)
        self.model_description = md
        self.fmi_version = int(md.fmiVersion.split(".")[0])
        if (self.fmi_version, interface) not in _CLASSES:
            raise PlantError(f"{path}: FMI {md.fmiVersion} is not supported (2.0 or 3.0)")
        self._methods = _METHODS[self.fmi_version]
        self._vrs = {v.name: v.valueReference for v in md.modelVariables}
        self.messages: list[str] = []
        identifier = md.coSimulation.modelIdentifier
        self.library_path = os.path.join(directory, "binaries",
                                         _PLATFORM_FOLDERS[self.fmi_version],
                                         identifier + fmpy.sharedLibraryExtension)
        with _LOADING:
            self._fmu = _CLASSES[self.fmi_version, interface](
                guid=md.guid, unzipDirectory=directory, modelIdentifier=identifier,
                instanceName=instance_name)
        if self.fmi_version == 3:
            self._fmu.instantiate(loggingOn=False, logMessage=self._make_logger(3))
        else:
            self._callbacks = self._make_callbacks()
            try:
                self._fmu.instantiate(callbacks=self._callbacks, loggingOn=False)
            except Exception:  # no instance, no more messages: its log is in self.messages
                _SINKS.pop(self._log_key, None)
                raise
        self._initialized = False

    def c_name(self, what: str) -> str:
        """The C function of this FMU's version that does ``what`` (a key of _METHODS)."""
        return self._methods[what][1]

    def _fmi(self, what: str, *args):
        """fmpy's method that does ``what`` in this FMU's FMI version, called with ``args``."""
        return getattr(self._fmu, self._methods[what][0])(*args)

    def _initialise(self, start_time: float) -> None:
        """Enter and exit initialisation mode at ``start_time``; start values are set before."""
        if self.fmi_version == 3:
            self._fmu.enterInitializationMode(startTime=float(start_time))
        else:
            self._fmu.setupExperiment(startTime=float(start_time))
            self._fmu.enterInitializationMode()
        self._fmu.exitInitializationMode()

    def _make_logger(self, version: int):
        messages = self.messages
        labels = tuple(s.name for s in FmiStatus)

        def record(status, category, message):
            label = labels[status] if 0 <= status < len(labels) else str(status)
            cat = category.decode("utf-8", "replace") if category else ""
            text = message.decode("utf-8", "replace") if message else ""
            if version == 3:  # FMI 3.0 escapes a literal '#' as '##' (#vr# names a variable)
                text = text.replace("##", "#")
            messages.append(f"[{label}] {cat}: {text}")

        if version == 3:
            return lambda env, status, category, message: record(status, category, message)
        return record

    def _make_callbacks(self) -> fmi2CallbackFunctions:
        """FMI 2.0's callbacks: the process's logger (formatted by fmpy's proxy) with this
        instance's key as the componentEnvironment it passes back."""
        self._log_key = next(_KEYS)
        _SINKS[self._log_key] = self._make_logger(2)
        cb = fmi2CallbackFunctions()
        cb.logger = _LOGGER
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_fmpy_calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(_fmpy_free)
        cb.componentEnvironment = self._log_key
        _format_through_proxy(cb)
        return cb

    def _call(self, what: str, fn: Callable, *args):
        """``fn(*args)``, a failure raised as :attr:`error` naming ``what`` and the log."""
        try:
            return fn(*args)
        except FMICallException:
            raise self.error(self._failure(f"{what} failed")) from None

    def _state_call(self, what: str, *args):
        return self._call(self.c_name(what), self._fmi, what, *args)

    def get_state(self):
        """Snapshot of the FMU's complete state (fmi2GetFMUstate); free it with free_state."""
        return self._state_call("get_state")

    def set_state(self, state) -> None:
        """Restore a snapshot taken by :meth:`get_state` (or the plant's deserialize)."""
        self._state_call("set_state", state)

    def free_state(self, state) -> None:
        """Release a snapshot."""
        self._state_call("free_state", state)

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
        _SINKS.pop(getattr(self, "_log_key", None), None)  # it logs nothing after its free

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
