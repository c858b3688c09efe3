"""What every instance of the SR-800 FMU shares: extraction, value references, its log, the life cycle."""

from __future__ import annotations

import atexit
import enum
import os
import shutil
from functools import lru_cache
from pathlib import Path

import fmpy
from fmpy import calloc as _fmpy_calloc
from fmpy import free as _fmpy_free
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

from .build import fmu_path

__all__ = ["FmiStatus", "PlantError", "FmuInstance", "unpacked_fmu"]


class FmiStatus(enum.IntEnum):
    """The fmi2Status codes the FMU's functions return."""

    OK = 0
    WARNING = 1
    DISCARD = 2
    ERROR = 3
    FATAL = 4
    PENDING = 5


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
        The FMU; :func:`scara_cosim.fmi.build.fmu_path` when omitted.

    Returns
    -------
    directory : str
        Folder the FMU was extracted to (removed at interpreter exit).
    model_description : fmpy.model_description.ModelDescription
    """
    path = Path(fmu_path() if path is None else path).resolve()
    return _unpack(str(path), path.stat().st_mtime)


class FmuInstance:
    """One instance of the FMU behind fmpy: extraction, value references, log, life cycle.

    Parameters
    ----------
    path : str or Path, optional
        The FMU; :func:`scara_cosim.fmi.build.fmu_path` when omitted.
    instance_name : str
        FMI instance name (appears in the FMU's log lines).
    fmu_class : type
        ``fmpy.fmi2.FMU2Slave`` (co-simulation) or ``FMU2Model`` (model exchange).

    Attributes
    ----------
    model_description : fmpy.model_description.ModelDescription
    messages : list of str
        Log lines the FMU sent, as ``"[STATUS] category: message"``.
    library_path : str
        The FMU's shared library in the extracted folder.
    """

    def __init__(self, path, instance_name: str, fmu_class) -> None:
        directory, md = unpacked_fmu(path)
        self.model_description = md
        self._vrs = {v.name: v.valueReference for v in md.modelVariables}
        self.messages: list[str] = []
        self._callbacks = self._make_callbacks()
        identifier = md.coSimulation.modelIdentifier
        self.library_path = os.path.join(directory, "binaries", fmpy.platform,
                                         identifier + fmpy.sharedLibraryExtension)
        self._fmu = fmu_class(guid=md.guid, unzipDirectory=directory,
                              modelIdentifier=identifier, instanceName=instance_name)
        self._fmu.instantiate(callbacks=self._callbacks, loggingOn=False)
        self._initialized = False

    def _make_callbacks(self) -> fmi2CallbackFunctions:
        messages = self.messages
        labels = tuple(s.name for s in FmiStatus)

        def logger(env, instance, status, category, message):
            label = labels[status] if 0 <= status < len(labels) else str(status)
            cat = category.decode("utf-8", "replace") if category else ""
            messages.append(f"[{label}] {cat}: {message.decode('utf-8', 'replace')}")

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
