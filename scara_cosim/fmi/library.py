"""The FMU's step-loop functions bound from its shared library with ctypes, without fmpy.

fmpy's methods wrap every call in Python and raise on a bad status; the step loop wants
the bare C calls, which cost a third as much and hand the status back. fmpy keeps its
own function pointers only in private attributes, so the adapter binds the functions it
needs itself, with the FMI 2.0 or the FMI 3.0 signatures.
"""

from __future__ import annotations

import atexit
import ctypes
from collections.abc import Callable
from functools import lru_cache
from typing import NamedTuple

__all__ = ["StepLibrary", "Fmi3StepLibrary", "step_library", "LAST_SUCCESSFUL_TIME",
           "RawStepFunctions", "raw_step_functions"]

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


class Fmi3StepLibrary:
    """``fmi3SetFloat64``, ``fmi3GetFloat64`` and ``fmi3DoStep`` of one library, in the
    shapes of :class:`StepLibrary`.

    ``set_real(c, vr, n, values)`` and ``get_real(c, vr, n, values)`` pass nValues = n
    (every variable is a scalar). FMI 3.0 has no status query: ``fmi3DoStep`` returns
    the last successful time through a pointer, so :meth:`step_function` makes the doStep
    of one instance together with where that time lands.

    Parameters
    ----------
    path : str
        The FMU's shared library (``binaries/x86_64-linux/``).
    """

    def __init__(self, path: str) -> None:
        self.path = path
        lib = ctypes.CDLL(path)
        self._lib = lib  # loaded for the life of the process, as in StepLibrary
        sized = [_component, ctypes.POINTER(ctypes.c_uint32), ctypes.c_size_t, _real_array,
                 ctypes.c_size_t]
        set_float64 = _bind(lib, "fmi3SetFloat64", sized)
        get_float64 = _bind(lib, "fmi3GetFloat64", sized)
        self.set_real = lambda c, vr, n, values: set_float64(c, vr, n, values, n)
        self.get_real = lambda c, vr, n, values: get_float64(c, vr, n, values, n)
        flag = ctypes.POINTER(ctypes.c_bool)
        self._do_step = _bind(lib, "fmi3DoStep",
                              [_component, ctypes.c_double, ctypes.c_double, ctypes.c_bool,
                               flag, flag, flag, _real_array])

    def step_function(self, component) -> tuple[Callable[[float, float], int], ctypes.c_double]:
        """``do_step(t, h)`` of ``component`` (noSetFMUStatePriorToCurrentPoint = false), and
        the c_double in which each call leaves the last successful time."""
        flags = [ctypes.c_bool() for _ in range(3)]  # eventHandlingNeeded, terminate, early
        last = ctypes.c_double(0.0)
        outputs = (*(ctypes.byref(f) for f in flags), ctypes.byref(last))
        do_step = self._do_step

        def step(t: float, h: float) -> int:
            return do_step(component, t, h, False, *outputs)

        step.outputs = (flags, last)  # keeps the buffers alive with the function
        return step, last


#: What pythonfmu's library (since 0.6.4; 0.7.0 here) exports to drop its Python state.
_PYTHONFMU_FINALIZE = "finalizePythonInterpreter"


def _release_python_state_at_exit(lib: ctypes.CDLL) -> bool:
    """If ``lib`` is a pythonfmu FMU's library, drop its Python state when this
    interpreter exits, before the C exit handlers run; whether it is one.

    pythonfmu keeps that state in a static ``std::shared_ptr`` and resets it in the
    library's destructor (``onLibraryUnload`` calls ``finalizePythonInterpreter``). A
    library that is still loaded when the process exits, as every library of a step loop
    is (ctypes never unloads), meets ``exit()`` in the wrong order: the C++ static
    destructors run first and free the shared pointer's control block, then ``_dl_fini``
    runs the destructor, which decrements the use count inside the freed block. That
    write lands on malloc's free-list links: glibc aborts later in the exit ("corrupted
    double-linked list", exit 134, in whichever library frees next) or not at all,
    depending on where the block went. Calling the same function from an ``atexit``
    handler resets the pointer while it is alive; the two calls at exit then find it
    empty and do nothing.
    """
    finalize = getattr(lib, _PYTHONFMU_FINALIZE, None)
    if finalize is None:
        return False
    finalize.argtypes = []
    finalize.restype = None
    atexit.register(finalize)
    return True


@lru_cache(maxsize=16)
def step_library(path: str, fmi_version: int = 2) -> StepLibrary | Fmi3StepLibrary:
    """The :class:`StepLibrary` (FMI 2.0) or :class:`Fmi3StepLibrary` of ``path``, loaded
    once per process (and kept loaded: see :func:`_release_python_state_at_exit`)."""
    library = Fmi3StepLibrary(path) if fmi_version == 3 else StepLibrary(path)
    _release_python_state_at_exit(library._lib)
    return library


class RawStepFunctions(NamedTuple):
    """The step loop's C functions with every pointer as ``void *``, for compiled callers.

    numba calls ctypes function objects from nopython code; with ``void *`` arguments it
    passes the addresses of its own arrays. The FMI 2.0 shapes are ``get(c, vr, n,
    values)``, ``set(c, vr, n, values)``, ``step(c, t, h, no_set_prior)``; FMI 3.0 adds
    nValues to get and set and doStep's four output pointers.
    """

    fmi_version: int
    get: Callable[..., int]
    set: Callable[..., int]
    step: Callable[..., int]


@lru_cache(maxsize=16)
def raw_step_functions(path: str, fmi_version: int = 2) -> RawStepFunctions:
    """:class:`RawStepFunctions` of the library ``path`` (loaded once per process)."""
    lib = step_library(path, fmi_version)._lib
    void, size, status = ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int
    if fmi_version == 3:
        values = ctypes.CFUNCTYPE(status, void, void, size, void, size)
        step = ctypes.CFUNCTYPE(status, void, ctypes.c_double, ctypes.c_double, ctypes.c_bool,
                                void, void, void, void)
        names = ("fmi3GetFloat64", "fmi3SetFloat64", "fmi3DoStep")
    else:
        values = ctypes.CFUNCTYPE(status, void, void, size, void)
        step = ctypes.CFUNCTYPE(status, void, ctypes.c_double, ctypes.c_double, ctypes.c_int)
        names = ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep")
    return RawStepFunctions(fmi_version, values((names[0], lib)), values((names[1], lib)),
                            step((names[2], lib)))
