"""The closed loop compiled with numba: Master's steps through the FMU's C functions, chunk by chunk.

Per step it does exactly what :meth:`scara_cosim.sim.master.Master._steps` does, in the
same order and with the same floating-point operations: read the outputs, log them, check
the tracking error, evaluate the controller's law (:mod:`scara_cosim.control.laws`, the
same source compiled), add the measurement noise and clip the torques as
:class:`~scara_cosim.control.base.CompiledLaw` says, check them, log and set them, advance
the controller state by forward Euler, and doStep. It returns to Python after a chunk or
at the first failure, with a code that the master turns into the same status, t_fail and
message as the Python loop. fmpy still instantiates, initialises, snapshots and frees the
FMU; only the three step calls are made from here.

numba's compiled code is cached beside these sources (``cache=True``): only the first run
after an install or an edit compiles (:func:`warm_up` says how long it took).
"""

from __future__ import annotations

import hashlib
import math
import re
import time
from pathlib import Path

import numba
import numpy as np
from numba import types
from numba.extending import register_jitable

from scara_cosim.control import laws
from scara_cosim.fmi import FmiStatus
from scara_cosim.model import INPUT_NAMES, OUTPUT_NAMES, dynamics, trajectory
from scara_cosim.model.trajectory import XD, YD

__all__ = ["LAW_SIGNATURE", "LawCompileError", "clear_stale_cache", "OK", "GET_FAILED",
           "OFF_BOUND", "NON_FINITE_TORQUE", "SET_FAILED", "STEP_FAILED", "compile_law",
           "clip_torques", "CompiledLoop", "warm_up"]

OK, GET_FAILED, OFF_BOUND, NON_FINITE_TORQUE, SET_FAILED, STEP_FAILED = range(6)
_WARNING = int(FmiStatus.WARNING)  # a status above it fails the run
_X, _Y = OUTPUT_NAMES.index("x"), OUTPUT_NAMES.index("y")
_N_IN, _N_OUT = len(INPUT_NAMES), len(OUTPUT_NAMES)

for _helper in (*dynamics.SCALAR_FUNCTIONS, *laws.HELPERS):
    register_jitable(_helper)

#: The sources compiled code of this module depends on. numba keys a function's cache on
#: its own file only, so an edit of the per-step model (dynamics.py) or of the column
#: constants would otherwise leave the laws' cached code stale.
_DEPENDENCIES = (__file__, laws.__file__, dynamics.__file__, trajectory.__file__)
_STAMP = "compiled-dependencies.sha256"


def clear_stale_cache(sources=_DEPENDENCIES, stamp: Path | None = None) -> bool:
    """Delete numba's cache beside ``sources`` when any of them changed since it was
    written (``stamp`` records their hash); True when it did."""
    digest = hashlib.sha256(b"".join(Path(f).read_bytes() for f in sources)).hexdigest()
    folders = {Path(f).parent / "__pycache__" for f in sources}
    stamp = Path(__file__).parent / "__pycache__" / _STAMP if stamp is None else stamp
    try:
        if stamp.read_text() == digest:
            return False
    except OSError:
        pass
    for folder in folders:
        for cached in (*folder.glob("*.nbi"), *folder.glob("*.nbc")):
            cached.unlink(missing_ok=True)
    try:
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(digest)
    except OSError:  # a read-only install: numba then caches elsewhere, as it says
        pass
    return True


clear_stale_cache()

_VEC = types.float64[::1]
_ROW = types.Array(types.float64, 1, "C", readonly=True)  # a row of a shared reference
#: What a compiled law is: law(t, xc, y, r, p, dxc) -> (tau1, tau2), on float64 arrays
#: (r read-only).
LAW_SIGNATURE = types.UniTuple(types.float64, 2)(types.float64, _VEC, _VEC, _ROW, _VEC, _VEC)
_LAW_TYPE = types.FunctionType(LAW_SIGNATURE)
_compiled_laws: dict = {}


class LawCompileError(ValueError):
    """numba could not compile a controller's law for :data:`LAW_SIGNATURE`."""


def compile_law(law):
    """The numba dispatcher of a law, compiled for :data:`LAW_SIGNATURE` (once per process).

    A law from outside :mod:`scara_cosim.control.laws` is compiled with bounds checks, so
    that a wrong index into ``p`` or ``xc`` raises IndexError instead of reading memory.

    Raises
    ------
    LawCompileError
        If the function is not in numba's nopython subset or has another signature; the
        message names the function and carries numba's.
    """
    found = _compiled_laws.get(law)
    if found is None:
        own = getattr(law, "__module__", None) == laws.__name__
        try:
            found = numba.njit(LAW_SIGNATURE, cache=True, boundscheck=not own)(law)
        except Exception as exc:  # numba's errors have no common base it guarantees
            name = f"{getattr(law, '__module__', '?')}.{getattr(law, '__qualname__', law)}"
            # numba's message is long and coloured: its plain first lines say what failed
            lines = [ln for ln in re.sub(r"\x1b\[[0-9;]*m", "", str(exc)).splitlines()
                     if ln.strip()]
            raise LawCompileError(f"numba cannot compile the law {name}: "
                                  f"{type(exc).__name__}: {' '.join(lines[:4])}") from None
        _compiled_laws[law] = found
    return found


@numba.njit(cache=True)
def clip_torques(tau1, tau2, limits, fail):
    """(code, tau1, tau2): the torques clipped to ``limits``, and NON_FINITE_TORQUE (the
    pair left in ``fail``) when one is not finite."""
    lim1, lim2 = limits[0], limits[1]
    # comparisons keep a NaN torque NaN, as the Python measurement wrapper does
    tau1 = lim1 if tau1 > lim1 else (-lim1 if tau1 < -lim1 else tau1)
    tau2 = lim2 if tau2 > lim2 else (-lim2 if tau2 < -lim2 else tau2)
    if not (math.isfinite(tau1) and math.isfinite(tau2)):
        fail[0], fail[1] = tau1, tau2
        return NON_FINITE_TORQUE, tau1, tau2
    return OK, tau1, tau2


@numba.njit(cache=True)
def _control(k, t, y, rows, law, p, xc, dxc, ym, noise, noise_rate, limits, bound2,
             out_log, tau_log, u, fail):
    """Everything between reading the outputs and setting the torques; a failure code."""
    for i in range(_N_OUT):
        out_log[k, i] = y[i]
    r = rows[k]
    ex, ey = r[XD] - y[_X], r[YD] - y[_Y]
    if not ex * ex + ey * ey <= bound2:  # also catches NaN outputs
        return OFF_BOUND
    seen = y
    if noise.shape[0] > 0:
        n = noise[int(t * noise_rate + 0.5)]
        for i in range(4):
            ym[i] = y[i] + n[i]
        seen = ym
    tau1, tau2 = law(t, xc, seen, r, p, dxc)
    code, tau1, tau2 = clip_torques(tau1, tau2, limits, fail)
    if code != OK:
        return code
    u[0] = tau1
    u[1] = tau2
    tau_log[k, 0] = tau1
    tau_log[k, 1] = tau2
    return OK


@numba.njit(cache=True)
def _advance_state(xc, dxc, dt):
    for i in range(xc.shape[0]):
        xc[i] += dt * dxc[i]


def _loop_fmi2(get, set_, step, comp, vr, k0, k1, dt, law, p, xc, dxc, y, ym, u, noise,
               noise_rate, limits, bound2, rows, out_log, tau_log, fail, step_outputs):
    vr_in, vr_out = vr[:_N_IN].ctypes.data, vr[_N_IN:].ctypes.data
    yp, up = y.ctypes.data, u.ctypes.data
    for k in range(k0, k1):
        t = k * dt
        fail[2] = k  # the step a law's exception (numba's bound check) leaves the loop at
        if get(comp, vr_out, _N_OUT, yp) > _WARNING:
            return k, GET_FAILED
        code = _control(k, t, y, rows, law, p, xc, dxc, ym, noise, noise_rate, limits,
                        bound2, out_log, tau_log, u, fail)
        if code != OK:
            return k, code
        if set_(comp, vr_in, _N_IN, up) > _WARNING:
            return k, SET_FAILED
        _advance_state(xc, dxc, dt)
        if step(comp, t, dt, 0) > _WARNING:
            return k + 1, STEP_FAILED
    return k1, OK


def _loop_fmi3(get, set_, step, comp, vr, k0, k1, dt, law, p, xc, dxc, y, ym, u, noise,
               noise_rate, limits, bound2, rows, out_log, tau_log, fail, step_outputs):
    vr_in, vr_out = vr[:_N_IN].ctypes.data, vr[_N_IN:].ctypes.data
    yp, up = y.ctypes.data, u.ctypes.data
    event, terminate, early, last = step_outputs[0], step_outputs[1], step_outputs[2], \
        step_outputs[3]
    for k in range(k0, k1):
        t = k * dt
        fail[2] = k  # the step a law's exception (numba's bound check) leaves the loop at
        if get(comp, vr_out, _N_OUT, yp, _N_OUT) > _WARNING:
            return k, GET_FAILED
        code = _control(k, t, y, rows, law, p, xc, dxc, ym, noise, noise_rate, limits,
                        bound2, out_log, tau_log, u, fail)
        if code != OK:
            return k, code
        if set_(comp, vr_in, _N_IN, up, _N_IN) > _WARNING:
            return k, SET_FAILED
        _advance_state(xc, dxc, dt)
        if step(comp, t, dt, False, event, terminate, early, last) > _WARNING:
            return k + 1, STEP_FAILED
    return k1, OK


_LOOP_SOURCES = {2: _loop_fmi2, 3: _loop_fmi3}
_loops: dict = {}


def _loop_for(functions):
    """The loop of one FMI version compiled for its C functions' types (cached on disk)."""
    version = functions.fmi_version
    found = _loops.get(version)
    if found is None:
        i64, f64, mat = types.int64, types.float64, types.float64[:, ::1]
        table = types.Array(types.float64, 2, "C", readonly=True)  # shared, read-only ok
        c_types = tuple(numba.typeof(f) for f in functions[1:])
        signature = types.UniTuple(i64, 2)(
            *c_types, i64, types.uint32[::1], i64, i64, f64, _LAW_TYPE, _VEC, _VEC, _VEC,
            _VEC, _VEC, _VEC, table, f64, _VEC, f64, table, mat, mat, _VEC, types.int64[::1])
        found = _loops[version] = numba.njit(signature, cache=True)(_LOOP_SOURCES[version])
    return found


class CompiledLoop:
    """The compiled step loop of one run: a plant binding, a law and the run's arrays.

    Parameters
    ----------
    binding : scara_cosim.fmi.co_simulation.CompiledBinding
        The plant instance's C functions and addresses.
    compiled : scara_cosim.control.base.CompiledLaw
        The controller's law, parameters, noise and limits.
    dt : float
    rows, out_log, tau_log : ndarray
        The reference table (rows k = 0..n) and the master's logs, written in place.
    """

    def __init__(self, binding, compiled, dt: float, rows, out_log, tau_log) -> None:
        f = binding.functions
        self._loop = _loop_for(f)
        self._law = compile_law(compiled.law)
        self._c = (f.get, f.set, f.step, binding.component,
                   np.array((*binding.vr_in, *binding.vr_out), dtype=np.uint32))
        self.dt = float(dt)
        self.p = np.array(compiled.parameters, dtype=np.float64)
        noise = compiled.noise
        self.noise = (np.zeros((0, 4)) if noise is None
                      else np.ascontiguousarray(noise, dtype=np.float64))
        self.noise_rate = float(compiled.noise_rate)
        self.limits = np.array(compiled.limits if compiled.limits is not None
                               else (math.inf, math.inf), dtype=np.float64)
        self.rows, self.out_log, self.tau_log = rows, out_log, tau_log
        self.y, self.ym, self.u = np.zeros(_N_OUT), np.zeros(4), np.zeros(_N_IN)
        self.fail = np.zeros(3)  # a non-finite torque pair, then the step now running
        self._step_outputs = np.array(binding.step_outputs, dtype=np.int64)

    def run(self, k0: int, k1: int, xc: list[float],
            divergence_bound: float) -> tuple[int, int]:
        """Steps k0..k1-1 from controller state ``xc`` (updated in place), the run failing
        at a tracking-error norm above ``divergence_bound``; (next k, code). ``y`` holds
        the last outputs read."""
        state = np.array(xc, dtype=np.float64)
        k, code = self._loop(*self._c, k0, k1, self.dt, self._law, self.p, state,
                             np.zeros(len(xc)), self.y, self.ym, self.u, self.noise,
                             self.noise_rate, self.limits, divergence_bound ** 2, self.rows,
                             self.out_log, self.tau_log, self.fail, self._step_outputs)
        xc[:] = state.tolist()
        return int(k), int(code)


def warm_up(fmu) -> tuple[float, int]:
    """Load the loop for ``fmu``'s FMI version and every built-in law, compiling what the
    cache does not hold; (seconds it took, how many functions were compiled anew)."""
    from scara_cosim.control import CONTROLLERS
    from scara_cosim.fmi import Plant

    start = time.perf_counter()
    plant = Plant(fmu)
    try:
        dispatchers = [_loop_for(plant.compiled_binding().functions)]
    finally:
        plant.close()
    dispatchers += [compile_law(cls.law) for cls in CONTROLLERS.values()]
    compiled_anew = sum(sum(d.stats.cache_misses.values()) for d in dispatchers)
    return time.perf_counter() - start, compiled_anew
