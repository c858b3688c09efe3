"""The master's steps when the controller is an FMU: plant and controller instance side by side, zero-order hold."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from scara_cosim.control.base import FmuLaw
from scara_cosim.fmi import FmiStatus, Plant
from scara_cosim.fmi.controller_fmu import ControllerFmuFailure
from scara_cosim.model import OUTPUT_NAMES
from scara_cosim.model.controller_interface import MEASURED_NAMES
from scara_cosim.model.trajectory import COLUMN_INDEX, XD, YD

__all__ = ["ControllerFmuLoop"]

_X, _Y = OUTPUT_NAMES.index("x"), OUTPUT_NAMES.index("y")
_NOISY = 4  # noise offsets q1, q2, qd1, qd2, the first four measured values


class ControllerFmuLoop:
    """Steps of a run whose controller is an FMU, as :class:`~.master.Master` runs them.

    Per step k: read the plant's y_k, log it and check the error bound; set the
    controller FMU's inputs (y_k with the measurement noise, and the reference row r_k);
    read its tau1, tau2 (with direct feedthrough the law of these inputs, without it
    what its previous step left: a one-step delay); clip, check and log them, set them
    on the plant; then doStep the controller and the plant from t_k over dt.

    Parameters
    ----------
    law : FmuLaw
        The controller FMU and the noise and saturation around it.
    plant : Plant
    dt : float
    held : list of 2 float
        The master's torque a one-step delay applies next, shared (snapshots and
        restores are the master's).
    hold : bool
        Apply each torque one step later (the master's own one-step delay, for a
        controller FMU with direct feedthrough); 0 on the first step.
    compiled : bool
        Make the steps in numba's loop (:mod:`.compiled_fmu`), the same numbers.
    rows : int
        Samples of the run (its steps and the last), the length of :attr:`logged`.

    Attributes
    ----------
    logged : ndarray, shape (rows, len(names))
        The values of the FMU's variables the run logs (``law.adapter.log_variables``),
        row k read at step k right after the torques, by one more GetReal; none is read
        when none is named.
    """

    def __init__(self, law: FmuLaw, plant: Plant, dt: float, held: list[float],
                 hold: bool = False, compiled: bool = False, rows: int = 0) -> None:
        self.controller = law.adapter
        self.plant, self.dt, self.held, self.hold = plant, dt, held, hold
        self.compiled = compiled
        self.compiled_loop = None  # made on the first compiled steps
        self.logged_names = tuple(getattr(self.controller, "log_variables", ()))
        self.logged = np.zeros((rows, len(self.logged_names)))
        self._read_logged = self._logged_values = None
        self._noise_table = law.noise
        self._noise = None if law.noise is None else law.noise.tolist()
        self._noise_rate = law.noise_rate
        self._lim = law.limits or (math.inf, math.inf)
        wiring = self.controller.description.wiring
        names = [c.source for c in wiring.inputs]  # the interface's value each input gets
        self._from_y = [(i, MEASURED_NAMES.index(n)) for i, n in enumerate(names)
                        if n in MEASURED_NAMES]
        self._from_r = [(i, COLUMN_INDEX[n]) for i, n in enumerate(names)
                        if n not in MEASURED_NAMES]
        self._sources = [0] * len(names)  # for the compiled loop: y index, or -1 - column
        for i, j in self._from_y:
            self._sources[i] = j
        for i, j in self._from_r:
            self._sources[i] = -1 - j
        # a map's factors and offsets, applied between plant and FMU (none: names only)
        self._converted = None if wiring.identity else wiring.inputs
        self._torque_conversions = None if wiring.identity else wiring.torques
        self.conversions = tuple([c.factor for c in group] + [c.offset for c in group]
                                 for group in (wiring.inputs, wiring.torques))
        self.instance = None

    def start(self) -> str:
        """Open (once) and initialise the instance; "" or why it failed."""
        try:
            if self.instance is None:
                self.instance = self.controller.open()
                self.compiled_loop = None  # bound to the instance's addresses
            self.instance.initialize(self.controller.parameter_values())
        except ControllerFmuFailure as exc:
            return str(exc)
        self._calls = self.instance.step_calls()
        if self.logged_names:
            self._read_logged, self._logged_values, _ = self.instance.reader(self.logged_names)
        return ""

    def close(self) -> None:
        """Free the instance."""
        self.compiled_loop = None
        if self.instance is not None:
            self.instance.close()
            self.instance = None

    def failure(self, what: str) -> str:
        """The reason of a failed call of the controller FMU, with its latest log line."""
        message = self.instance.last_message()
        text = f"the controller FMU's {self.instance.fmi_names[what]} failed"
        return f"{text}: {message}" if message else text

    def _measured(self, k: int, y) -> list[float]:
        values = list(y)
        if self._noise is not None:
            n = self._noise[int(k * self.dt * self._noise_rate + 0.5)]
            for i in range(_NOISY):
                values[i] += n[i]
        return values

    def torque(self, k: int, y, r) -> tuple[int, str, float, float]:
        """Inputs at step k in, torques out: (0, "", tau1, tau2) or (k, what failed, ...)."""
        inst, warning = self.instance, FmiStatus.WARNING
        write, read, _ = self._calls
        ym, buf = self._measured(k, y), inst.inputs
        for i, j in self._from_y:
            buf[i] = ym[j]
        for i, j in self._from_r:
            buf[i] = r[j]
        if self._converted is not None:
            for i, conversion in enumerate(self._converted):
                buf[i] = conversion.apply(buf[i])
        if write() > warning:
            return 1, self.failure("set"), 0.0, 0.0
        if read() > warning:
            return 1, self.failure("get"), 0.0, 0.0
        if self._read_logged is not None:
            if self._read_logged() > warning:
                return 1, self.failure("get"), 0.0, 0.0
            self.logged[k] = self._logged_values
        tau1, tau2 = inst.outputs[0], inst.outputs[1]
        if self._torque_conversions is not None:
            first, second = self._torque_conversions
            tau1, tau2 = first.apply(tau1), second.apply(tau2)
        lim1, lim2 = self._lim
        tau1 = lim1 if tau1 > lim1 else (-lim1 if tau1 < -lim1 else tau1)
        tau2 = lim2 if tau2 > lim2 else (-lim2 if tau2 < -lim2 else tau2)
        return 0, "", tau1, tau2

    def steps(self, k0: int, k1: int, rows, out_log, tau_log, bound2: float,
              fail: Callable[..., None]) -> int:
        """Steps [k0, k1) in Python; the next k. A failure calls ``fail(k, reason,
        n_logged, fmu, status)`` as the master's own loop does and returns early. ``rows``
        are the reference rows as lists."""
        read_y, write_u, plant_step = self.plant.step_calls()
        names = self.plant.fmi_names
        y, u, dt, warning = self.plant.outputs, self.plant.inputs, self.dt, int(FmiStatus.WARNING)
        controller_step = self._calls.do_step
        held, hold, isfinite = self.held, self.hold, math.isfinite
        for k in range(k0, k1):
            t = k * dt
            if read_y() > warning:
                fail(k, f"{names['get']} failed", k, True)
                return k
            out_log[k] = y
            r = rows[k]
            ex, ey = r[XD] - y[_X], r[YD] - y[_Y]
            if not ex * ex + ey * ey <= bound2:
                fail(k, None, k)
                return k
            bad, why, tau1, tau2 = self.torque(k, y, r)
            if bad:
                fail(k, why, k, False, "error")
                return k
            if not (isfinite(tau1) and isfinite(tau2)):
                fail(k, f"non-finite controller torque ({tau1!r}, {tau2!r}); not sent to "
                        "the FMU", k)
                return k
            if hold:
                tau1, tau2, held[0], held[1] = held[0], held[1], tau1, tau2
            u[0], u[1] = tau1, tau2
            tau_log[k] = u
            if write_u() > warning:
                fail(k, f"{names['set']} of the torques failed", k, True)
                return k
            if controller_step(t, dt) > warning:
                fail(k, self.failure("step"), k + 1, False, "error")
                return k + 1
            if plant_step(t, dt) > warning:
                fail(k, f"{names['step']} failed", k + 1, True)
                return k + 1
        return k1

    def compiled_steps(self, k0: int, k1: int, table, out_log, tau_log,
                       bound: float) -> tuple[int, int]:
        """Steps [k0, k1) in numba's loop: (next k, failure code of
        :mod:`.compiled` or :mod:`.compiled_fmu`). ``table`` is the reference as an array."""
        from . import compiled_fmu  # numba loads only for runs that use it

        if self.compiled_loop is None:
            vrs = self.instance.reader(self.logged_names)[2] if self.logged_names else ()
            self.compiled_loop = compiled_fmu.CompiledFmuLoop(
                self.plant.compiled_binding(), self.instance.compiled_binding(),
                self._sources, self.conversions, self.dt, self._noise_table,
                self._noise_rate, self._lim, self.hold, table, out_log, tau_log,
                logged=(vrs, self.logged))
        return self.compiled_loop.run(k0, k1, self.held, bound)

    def call_failure(self, k: int, code: int) -> tuple[int, str]:
        """When and why a call of the controller FMU's own failed, for the compiled loop's
        ``code`` at the k it returned (a failed doStep returns the step after it)."""
        from . import compiled_fmu as c

        if code == c.CONTROLLER_STEP_FAILED:
            return k - 1, self.failure("step")
        return k, self.failure("set" if code == c.CONTROLLER_SET_FAILED else "get")

    def final_torque(self, k: int, y, r) -> tuple[float, float] | None:
        """The torque the controller would hold next at the last sample, or None."""
        bad, _, tau1, tau2 = self.torque(k, y, r)
        if bad:
            return None
        return tuple(self.held) if self.hold else (tau1, tau2)

    def snapshot(self) -> object:
        """The instance's FMU state, or None when it cannot get and set it."""
        if not self.controller.description.can_snapshot:
            return None
        return self.instance.get_state()

    def restore(self, state) -> None:
        """Back to a snapshot of :meth:`snapshot`."""
        if state is not None:
            self.instance.set_state(state)

    def free_state(self, state) -> None:
        """Release a snapshot."""
        if state is not None and self.instance is not None:
            self.instance.free_state(state)
