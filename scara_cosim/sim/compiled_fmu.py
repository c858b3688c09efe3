"""The controller-FMU loop compiled with numba: plant and controller FMU stepped through their C functions.

Per step it does what :meth:`scara_cosim.sim.fmu_loop.ControllerFmuLoop.steps` does, in
the same order and with the same floating-point operations, for either FMI version of
either FMU: numba picks the C call's shape from the function's type (FMI 3.0 passes
nValues, and its doStep four output pointers). It returns to Python after a chunk or at
the first failure, with a code the controller-FMU loop turns into the same status and
message as its Python steps.
"""

from __future__ import annotations

import numba
import numpy as np
from numba.extending import overload

from scara_cosim.fmi import FmiStatus
from scara_cosim.model import INPUT_NAMES, OUTPUT_NAMES
from scara_cosim.model.trajectory import XD, YD

from .compiled import GET_FAILED, OFF_BOUND, OK, SET_FAILED, STEP_FAILED, clip_torques

__all__ = ["CONTROLLER_SET_FAILED", "CONTROLLER_GET_FAILED", "CONTROLLER_STEP_FAILED",
           "CompiledFmuLoop"]

#: Failure codes of the controller FMU's own calls, after those of the plant's.
CONTROLLER_SET_FAILED, CONTROLLER_GET_FAILED, CONTROLLER_STEP_FAILED = range(
    STEP_FAILED + 1, STEP_FAILED + 4)
_WARNING = int(FmiStatus.WARNING)
_X, _Y = OUTPUT_NAMES.index("x"), OUTPUT_NAMES.index("y")
_N_IN, _N_OUT = len(INPUT_NAMES), len(OUTPUT_NAMES)


def _values(fn, component, vr, n, values):
    """``fn(component, vr, n, values)``: GetReal / SetReal, or their FMI 3.0 forms."""


@overload(_values)
def _values_shape(fn, component, vr, n, values):
    if len(fn.sig.args) == 5:  # fmi3GetFloat64 / fmi3SetFloat64 take nValues too
        return lambda fn, component, vr, n, values: fn(component, vr, n, values, n)
    return lambda fn, component, vr, n, values: fn(component, vr, n, values)


def _step(fn, component, t, dt, outputs):
    """``fn(component, t, dt, ...)``: doStep, with FMI 3.0's output pointers ``outputs``."""


@overload(_step)
def _step_shape(fn, component, t, dt, outputs):
    if len(fn.sig.args) == 8:
        return lambda fn, component, t, dt, outputs: fn(
            component, t, dt, False, outputs[0], outputs[1], outputs[2], outputs[3])
    return lambda fn, component, t, dt, outputs: fn(component, t, dt, 0)


@numba.njit(cache=True)
def _converted(value, factor, offset):
    """A map's ``factor * value + offset``, the offset added only when not 0 (as
    :meth:`scara_cosim.fmi.variable_map.Conversion.apply`)."""
    out = value * factor
    return out + offset if offset != 0.0 else out


@numba.njit(cache=True)
def _inputs(k, t, y, r, ym, sources, cin, noise, noise_rate, factors, offsets):
    """The controller's inputs at step k: measured outputs (with noise) and reference,
    through the variable map's factors and offsets."""
    for i in range(_N_OUT):
        ym[i] = y[i]
    if noise.shape[0] > 0:
        n = noise[int(t * noise_rate + 0.5)]
        for i in range(4):
            ym[i] = y[i] + n[i]
    for i in range(sources.shape[0]):
        j = sources[i]
        cin[i] = _converted(ym[j] if j >= 0 else r[-1 - j], factors[i], offsets[i])


@numba.njit(cache=True)
def _torques(k, cout, limits, held, hold, u, tau_log, fail):
    """Clip, check, hold and log the controller's torques; a failure code."""
    code, tau1, tau2 = clip_torques(cout[0], cout[1], limits, fail)
    if code != OK:
        return code
    if hold:
        tau1, tau2, held[0], held[1] = held[0], held[1], tau1, tau2
    u[0], u[1] = tau1, tau2
    tau_log[k, 0], tau_log[k, 1] = tau1, tau2
    return OK


@numba.njit(cache=True)
def _read_logged(c_get, c_comp, c_vr_log, values, k, logged):
    """GetReal of the logged variables into row k of ``logged``; False when it failed."""
    n = logged.shape[1]
    if _values(c_get, c_comp, c_vr_log, n, values.ctypes.data) > _WARNING:
        return False
    for i in range(n):
        logged[k, i] = values[i]
    return True


@numba.njit(cache=True)
def _loop(plant, controller, k0, k1, dt, buffers, sources, conversions, noise, noise_rate,
          limits, hold, bound2, rows, out_log, tau_log, c_vr_log, logged):
    """Steps [k0, k1): (next k, code). ``plant`` and ``controller`` are (get, set, step,
    component, value-reference addresses..., doStep outputs) tuples; ``conversions`` the
    map's (input factors, input offsets, torque factors, torque offsets); ``c_vr_log`` the
    address of the logged variables' value references, ``logged`` their log."""
    p_get, p_set, p_step, p_comp, p_vr_out, p_vr_in, p_outs = plant
    c_set, c_get, c_step, c_comp, c_vr_in, c_vr_out, c_outs = controller
    y, ym, u, cin, cout, held, fail, values = buffers
    f_in, o_in, f_out, o_out = conversions
    yp, up, cinp, coutp = y.ctypes.data, u.ctypes.data, cin.ctypes.data, cout.ctypes.data
    some = logged.shape[1] > 0  # none named: no call, as in the Python steps
    n_c = sources.shape[0]  # its declared inputs: none is nValues 0 (cin keeps one slot)
    for k in range(k0, k1):
        t = k * dt
        if _values(p_get, p_comp, p_vr_out, _N_OUT, yp) > _WARNING:
            return k, GET_FAILED
        for i in range(_N_OUT):
            out_log[k, i] = y[i]
        r = rows[k]
        ex, ey = r[XD] - y[_X], r[YD] - y[_Y]
        if not ex * ex + ey * ey <= bound2:  # also catches NaN outputs
            return k, OFF_BOUND
        _inputs(k, t, y, r, ym, sources, cin, noise, noise_rate, f_in, o_in)
        if _values(c_set, c_comp, c_vr_in, n_c, cinp) > _WARNING:
            return k, CONTROLLER_SET_FAILED
        if _values(c_get, c_comp, c_vr_out, 2, coutp) > _WARNING:
            return k, CONTROLLER_GET_FAILED
        for i in range(2):
            cout[i] = _converted(cout[i], f_out[i], o_out[i])
        if some and not _read_logged(c_get, c_comp, c_vr_log, values, k, logged):
            return k, CONTROLLER_GET_FAILED
        code = _torques(k, cout, limits, held, hold, u, tau_log, fail)
        if code != OK:
            return k, code
        if _values(p_set, p_comp, p_vr_in, _N_IN, up) > _WARNING:
            return k, SET_FAILED
        if _step(c_step, c_comp, t, dt, c_outs) > _WARNING:
            return k + 1, CONTROLLER_STEP_FAILED
        if _step(p_step, p_comp, t, dt, p_outs) > _WARNING:
            return k + 1, STEP_FAILED
    return k1, OK


class CompiledFmuLoop:
    """The compiled steps of one run whose controller is an FMU.

    Parameters
    ----------
    plant : scara_cosim.fmi.co_simulation.CompiledBinding
    controller : scara_cosim.fmi.controller_fmu.ControllerBinding
    sources : sequence of int
        Per controller input: index into the measured outputs (>= 0), or ``-1 - column``
        of the reference.
    conversions : pair of sequences
        The variable map's factors then offsets, of the inputs and of the two torques
        (:attr:`scara_cosim.sim.fmu_loop.ControllerFmuLoop.conversions`).
    dt : float
    noise, noise_rate, limits
        As :class:`scara_cosim.control.base.FmuLaw` (``limits`` a pair, inf for none).
    hold : bool
        The master's own one-step delay.
    rows, out_log, tau_log : ndarray
        The reference table and the master's logs, written in place.
    logged : (value references, ndarray), optional
        The controller FMU's variables to log and their log (rows by columns), written
        in place; by default none.
    """

    def __init__(self, plant, controller, sources, conversions, dt: float, noise,
                 noise_rate: float, limits, hold: bool, rows, out_log, tau_log,
                 logged=((), None)) -> None:
        vr_log, self.logged = logged
        if self.logged is None:
            self.logged = np.zeros((len(out_log), 0))
        # the value references stay alive with the loop: the tuples hold their addresses
        self._vrs = [np.array(v, dtype=np.uint32) for v in
                     (plant.vr_out, plant.vr_in, controller.vr_in, controller.vr_out,
                      tuple(vr_log) or (0,))]
        p_out, p_in, c_in, c_out, self._vr_log = (v.ctypes.data for v in self._vrs)
        pf, cf = plant.functions, controller.functions
        self._plant = (pf.get, pf.set, pf.step, plant.component, p_out, p_in,
                       np.array(plant.step_outputs, dtype=np.int64))
        self._controller = (cf.set, cf.get, cf.step, controller.component, c_in, c_out,
                            np.array(controller.step_outputs, dtype=np.int64))
        self.sources = np.array(sources, dtype=np.int64)
        n_in = len(sources)
        inputs, torques = (np.array(c, dtype=np.float64) for c in conversions)
        self.conversions = (inputs[:n_in].copy(), inputs[n_in:].copy(), torques[:2].copy(),
                            torques[2:].copy())
        self.dt, self.hold = float(dt), bool(hold)
        self.noise = (np.zeros((0, 4)) if noise is None
                      else np.ascontiguousarray(noise, dtype=np.float64))
        self.noise_rate = float(noise_rate)
        self.limits = np.array(limits, dtype=np.float64)
        self.rows, self.out_log, self.tau_log = rows, out_log, tau_log
        self.y, self.u = np.zeros(_N_OUT), np.zeros(_N_IN)
        self.held = np.zeros(2)
        self.fail = np.zeros(2)  # a non-finite torque pair
        self._buffers = (self.y, np.zeros(_N_OUT), self.u, np.zeros(max(1, len(sources))),
                         np.zeros(2), self.held, self.fail,
                         np.zeros(max(1, self.logged.shape[1])))

    def run(self, k0: int, k1: int, held: list[float], bound: float) -> tuple[int, int]:
        """Steps k0..k1-1 from the held torque ``held`` (updated in place); (next k, code)."""
        self.held[:] = held
        k, code = _loop(self._plant, self._controller, k0, k1, self.dt, self._buffers,
                        self.sources, self.conversions, self.noise, self.noise_rate,
                        self.limits, self.hold, bound * bound, self.rows, self.out_log,
                        self.tau_log, self._vr_log, self.logged)
        held[:] = self.held.tolist()
        return int(k), int(code)
