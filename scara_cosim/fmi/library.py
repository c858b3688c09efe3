"""The FMU's step-loop functions bound from its shared library with ctypes, without fmpy.

fmpy's methods wrap every call in Python and raise on a bad status; the step loop wants
the bare C calls, which cost a third as much and hand the status back. fmpy keeps its
own function pointers only in private attributes, so the adapter binds the four
functions it needs itself, with the FMI 2.0 signatures.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from functools import lru_cache

__all__ = ["StepLibrary", "step_library", "LAST_SUCCESSFUL_TIME"]

_component = ctypes.c_void_p
_vr_array = ctypes.POINTER(ctypes.c_uint)  # const fmi2ValueReference[]
_real_array = ctypes.POINTER(ctypes.c_double)  # fmi2Real[]
_status = ctypes.c_int  # fmi2Status

#: fmi2StatusKind fmi2LastSuccessfulTime: how far a failed doStep got.
LAST_SUCCESSFUL_TIME = 2


def _bind(lib: ctypes.CDLL, name: str, argtypes: list) -> Callable[..., int]:
    fn = getattr(lib, name)
    fn.argtypes = argtypes
    fn.restype = _status
    return fn


class StepLibrary:
    """``fmi2SetReal``, ``fmi2GetReal``, ``fmi2DoStep`` and ``fmi2GetRealStatus`` of one library.

    Each attribute is a ctypes function taking the fmi2Component first and returning
    the fmi2Status as an int; none of them raises on a bad status. ``do_step(c, t, h)``
    passes noSetFMUStatePriorToCurrentPoint = false.

    Parameters
    ----------
    path : str
        The FMU's shared library. Loading it again where fmpy already has returns the
        same library, so an fmi2Component made by fmpy is valid here.
    """

    def __init__(self, path: str) -> None:
        self.path = path
        lib = ctypes.CDLL(path)
        # The library stays loaded for the life of the process (ctypes never unloads),
        # also after fmpy's freeInstance has released its own handle.
        self._lib = lib
        sized = [_component, _vr_array, ctypes.c_size_t, _real_array]
        self.set_real = _bind(lib, "fmi2SetReal", sized)
        self.get_real = _bind(lib, "fmi2GetReal", sized)
        # doStep's last argument, noSetFMUStatePriorToCurrentPoint, defaults to false here:
        # the FP search restores snapshots taken before the current point.
        do_step = ctypes.CFUNCTYPE(_status, _component, ctypes.c_double, ctypes.c_double,
                                   ctypes.c_int)
        self.do_step = do_step(("fmi2DoStep", lib), ((1, "c"), (1, "current_time"),
                                                     (1, "step_size"), (1, "no_set_prior", 0)))
        self.get_real_status = _bind(lib, "fmi2GetRealStatus",
                                     [_component, ctypes.c_int, _real_array])


@lru_cache(maxsize=4)
def step_library(path: str) -> StepLibrary:
    """The :class:`StepLibrary` of ``path``, loaded once per process."""
    return StepLibrary(path)
