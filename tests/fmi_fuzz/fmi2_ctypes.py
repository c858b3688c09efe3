"""The raw FMI 2.0 C API of an FMU's shared library, bound with ctypes (no fmpy): for the fuzzer."""

from __future__ import annotations

import ctypes
import ctypes.util
from ctypes import (CFUNCTYPE, POINTER, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p)

__all__ = ["STATUS_NAMES", "OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING",
           "MODEL_EXCHANGE", "CO_SIMULATION", "Library", "Callbacks", "EventInfo",
           "real_array", "uint_array", "FUNCTION_NAMES"]

OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)
STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
MODEL_EXCHANGE, CO_SIMULATION = 0, 1

_Logger = CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p)
_Allocate = CFUNCTYPE(c_void_p, c_size_t, c_size_t)
_Free = CFUNCTYPE(None, c_void_p)
_StepFinished = CFUNCTYPE(None, c_void_p, c_int)


class _CallbackStruct(ctypes.Structure):
    _fields_ = [("logger", _Logger), ("allocateMemory", c_void_p), ("freeMemory", c_void_p),
                ("stepFinished", _StepFinished), ("componentEnvironment", c_void_p)]


class EventInfo(ctypes.Structure):
    """fmi2EventInfo."""

    _fields_ = [("newDiscreteStatesNeeded", c_int), ("terminateSimulation", c_int),
                ("nominalsOfContinuousStatesChanged", c_int),
                ("valuesOfContinuousStatesChanged", c_int), ("nextEventTimeDefined", c_int),
                ("nextEventTime", c_double)]


_LIBC = ctypes.CDLL(ctypes.util.find_library("c"))


class Callbacks:
    """fmi2CallbackFunctions with libc's calloc/free and a logger that keeps the messages.

    The FMU gets the C allocator itself, not a Python wrapper, so a memory checker sees
    every allocation. ``log=False`` passes a NULL logger, which the FMU must tolerate.
    """

    def __init__(self, log: bool = True):
        self.messages: list[tuple[int, str]] = []
        self.logs = log

        def logger(env, name, status, category, message):
            self.messages.append((status, (message or b"").decode(errors="replace")))

        self._logger = _Logger(logger) if log else _Logger()
        self.struct = _CallbackStruct(
            self._logger, ctypes.cast(_LIBC.calloc, c_void_p).value,
            ctypes.cast(_LIBC.free, c_void_p).value, _StepFinished(), None)


def real_array(values):
    """A C double array holding ``values``."""
    return (c_double * len(values))(*values)


def uint_array(values):
    """A C unsigned int array holding ``values`` (each taken modulo 2**32)."""
    return (c_uint * len(values))(*[v & 0xFFFFFFFF for v in values])


# name: argument types after the component (all return fmi2Status unless listed below)
_PROTOTYPES = {
    "fmi2SetDebugLogging": [c_int, c_size_t, POINTER(c_char_p)],
    "fmi2SetupExperiment": [c_int, c_double, c_double, c_int, c_double],
    "fmi2EnterInitializationMode": [],
    "fmi2ExitInitializationMode": [],
    "fmi2Terminate": [],
    "fmi2Reset": [],
    "fmi2GetReal": [POINTER(c_uint), c_size_t, POINTER(c_double)],
    "fmi2GetInteger": [POINTER(c_uint), c_size_t, POINTER(c_int)],
    "fmi2GetBoolean": [POINTER(c_uint), c_size_t, POINTER(c_int)],
    "fmi2GetString": [POINTER(c_uint), c_size_t, POINTER(c_char_p)],
    "fmi2SetReal": [POINTER(c_uint), c_size_t, POINTER(c_double)],
    "fmi2SetInteger": [POINTER(c_uint), c_size_t, POINTER(c_int)],
    "fmi2SetBoolean": [POINTER(c_uint), c_size_t, POINTER(c_int)],
    "fmi2SetString": [POINTER(c_uint), c_size_t, POINTER(c_char_p)],
    "fmi2GetFMUstate": [POINTER(c_void_p)],
    "fmi2SetFMUstate": [c_void_p],
    "fmi2FreeFMUstate": [POINTER(c_void_p)],
    "fmi2SerializedFMUstateSize": [c_void_p, POINTER(c_size_t)],
    "fmi2SerializeFMUstate": [c_void_p, c_void_p, c_size_t],
    "fmi2DeSerializeFMUstate": [c_void_p, c_size_t, POINTER(c_void_p)],
    "fmi2GetDirectionalDerivative": [POINTER(c_uint), c_size_t, POINTER(c_uint), c_size_t,
                                     POINTER(c_double), POINTER(c_double)],
    "fmi2EnterEventMode": [],
    "fmi2NewDiscreteStates": [POINTER(EventInfo)],
    "fmi2EnterContinuousTimeMode": [],
    "fmi2CompletedIntegratorStep": [c_int, POINTER(c_int), POINTER(c_int)],
    "fmi2SetTime": [c_double],
    "fmi2SetContinuousStates": [POINTER(c_double), c_size_t],
    "fmi2GetDerivatives": [POINTER(c_double), c_size_t],
    "fmi2GetEventIndicators": [POINTER(c_double), c_size_t],
    "fmi2GetContinuousStates": [POINTER(c_double), c_size_t],
    "fmi2GetNominalsOfContinuousStates": [POINTER(c_double), c_size_t],
    "fmi2SetRealInputDerivatives": [POINTER(c_uint), c_size_t, POINTER(c_int), POINTER(c_double)],
    "fmi2GetRealOutputDerivatives": [POINTER(c_uint), c_size_t, POINTER(c_int),
                                     POINTER(c_double)],
    "fmi2DoStep": [c_double, c_double, c_int],
    "fmi2CancelStep": [],
    "fmi2GetStatus": [c_int, POINTER(c_int)],
    "fmi2GetRealStatus": [c_int, POINTER(c_double)],
    "fmi2GetIntegerStatus": [c_int, POINTER(c_int)],
    "fmi2GetBooleanStatus": [c_int, POINTER(c_int)],
    "fmi2GetStringStatus": [c_int, POINTER(c_char_p)],
}

FUNCTION_NAMES = tuple(_PROTOTYPES)


class Library:
    """The FMI 2.0 functions of one shared object, each callable as ``lib.fmi2DoStep(c, ...)``.

    The library stays loaded for the life of the object (ctypes never unloads it), so
    instances can be created and freed with ``fmi2FreeInstance`` as often as wanted.
    """

    def __init__(self, so_path: str):
        self.dll = ctypes.CDLL(so_path)
        self.fmi2Instantiate = self.dll.fmi2Instantiate
        self.fmi2Instantiate.argtypes = [c_char_p, c_int, c_char_p, c_char_p,
                                         POINTER(_CallbackStruct), c_int, c_int]
        self.fmi2Instantiate.restype = c_void_p
        self.fmi2FreeInstance = self.dll.fmi2FreeInstance
        self.fmi2FreeInstance.argtypes = [c_void_p]
        self.fmi2FreeInstance.restype = None
        for name in ("fmi2GetVersion", "fmi2GetTypesPlatform"):
            fn = getattr(self.dll, name)
            fn.argtypes, fn.restype = [], c_char_p
            setattr(self, name, fn)
        for name, args in _PROTOTYPES.items():
            fn = getattr(self.dll, name)
            fn.argtypes = [c_void_p, *args]
            fn.restype = c_int
            setattr(self, name, fn)

    def instantiate(self, name, kind: int, guid, resources: str, callbacks: Callbacks | None,
                    logging_on: bool = False):
        """Call fmi2Instantiate; ``callbacks=None`` passes a NULL callback struct."""
        struct = ctypes.byref(callbacks.struct) if callbacks is not None else None
        return self.fmi2Instantiate(name, kind, guid, resources.encode(), struct, 0,
                                    int(logging_on))
