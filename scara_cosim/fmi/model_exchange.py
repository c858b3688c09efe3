"""Plant adapter, model-exchange side: the SR-800 FMU (FMI 2.0 or 3.0) at a state, for analysis."""

from __future__ import annotations

import ctypes
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from fmpy.fmi1 import FMICallException

from scara_cosim.model import INPUT_NAMES, STATE_NAMES, PlantParameters, nominal_parameters

from .instance import FmuInstance

__all__ = ["PlantEvaluationError", "ModelExchangePlant"]

_DERIVATIVE_NAMES = tuple(f"der({n})" for n in STATE_NAMES)


class PlantEvaluationError(RuntimeError):
    """The FMU refused a state or input (e.g. M not positive definite for this FP)."""


class ModelExchangePlant(FmuInstance):
    """One model-exchange instance of the SR-800 FMU, opened at a given state.

    The friction mode of each joint is a discrete state the FMU sets at initialisation
    from the start velocities; a joint started with ``qd_i != 0`` slides the way it moves,
    and stays in that mode while the instance is only evaluated (no event mode is
    entered). Evaluate it only near the state it was opened at.

    Parameters
    ----------
    x0 : sequence of 4 floats
        State ``[q1, q2, qd1, qd2]`` to initialise at.
    params : PlantParameters, optional
        Plant coefficients, FP included; :func:`nominal_parameters` when omitted.
        ``t_perturb`` is forced to 0 so that FP acts at every time.
    fmu : str or Path, optional
        The FMU file; :func:`scara_cosim.fmi.build.fmu_path` when omitted.
    instance_name : str
        FMI instance name.

    Raises
    ------
    PlantEvaluationError
        If the FMU rejects the parameters or the start state.
    """

    def __init__(self, x0: Sequence[float], params: PlantParameters | None = None,
                 fmu: str | Path | None = None, instance_name: str = "analysis") -> None:
        super().__init__(fmu, instance_name, "me")
        self._vr = self._vrs
        self._x = np.zeros(4)
        self._dx = np.zeros(4)
        self._vr_tau = [self._vr[n] for n in INPUT_NAMES]
        self._vr_known = [self._vr[n] for n in STATE_NAMES + INPUT_NAMES]
        self._vr_der = [self._vr[n] for n in _DERIVATIVE_NAMES]
        self._px = self._x.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        self._pdx = self._dx.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        try:
            self._start(x0, params)
        except PlantEvaluationError:
            self.close()
            raise

    def _start(self, x0: Sequence[float], params: PlantParameters | None) -> None:
        """Set the start values and initialise at x0; the instance is fresh or just reset."""
        self.params = nominal_parameters() if params is None else params
        start = self.params.as_start_values()
        start["t_perturb"] = 0.0
        start.update(zip(STATE_NAMES, (float(v) for v in x0)))
        try:
            self._fmi("set", [self._vr[k] for k in start], list(start.values()))
            self._initialise(0.0)
            self._initialized = True
            # Event iteration settles the friction modes before continuous-time mode.
            while self._fmi("discrete_states")[0]:
                pass
            self._fmu.enterContinuousTimeMode()
        except FMICallException as exc:
            raise PlantEvaluationError(
                f"FMU rejected x0={list(x0)} with FP={self.params.FP}: {exc}") from None

    def restart(self, x0: Sequence[float], params: PlantParameters | None = None) -> None:
        """Reset the instance and open it again at x0, as a new one would be.

        The FMU's reset restores every variable's start value and the instance's whole
        state, so the results are those of a fresh instance (without loading the library
        again). The log starts empty, too.

        Raises
        ------
        PlantEvaluationError
            If the FMU refuses the reset, the parameters or the start state; the
            instance is then in no known state and should be closed.
        """
        self.messages.clear()  # in place: the FMU's logger appends to this very list
        self._initialized = False
        try:
            self._fmi("reset")
        except FMICallException as exc:
            raise PlantEvaluationError(f"FMU refused the reset: {exc}") from None
        self._start(x0, params)

    def _put(self, t: float, x: Sequence[float], tau: Sequence[float]) -> None:
        self._x[:] = x
        try:
            self._fmu.setTime(float(t))
            self._fmu.setContinuousStates(self._px, 4)
            self._fmi("set", self._vr_tau, [float(tau[0]), float(tau[1])])
        except FMICallException as exc:
            raise PlantEvaluationError(
                f"FMU rejected x={list(x)}, tau={list(tau)} (FP={self.params.FP}): {exc}"
            ) from None

    def derivatives(self, t: float, x: Sequence[float], tau: Sequence[float]) -> np.ndarray:
        """State derivative ``[qd1, qd2, qdd1, qdd2]`` at state x and torques tau.

        Raises
        ------
        PlantEvaluationError
            If the FMU rejects the state or the torques.
        """
        self._put(t, x, tau)
        try:
            self._fmi("derivatives", self._pdx, 4)
        except FMICallException as exc:
            raise PlantEvaluationError(f"getDerivatives failed at x={list(x)}: {exc}") from None
        return self._dx.copy()

    def directional_jacobian(self, t: float, x: Sequence[float],
                             tau: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """The FMU's analytic Jacobian (A, B) of the derivatives at (x, tau).

        Built column by column from ``fmi2GetDirectionalDerivative`` (or FMI 3.0's).

        Raises
        ------
        PlantEvaluationError
            If the FMU rejects the state, the torques or the call.
        """
        self._put(t, x, tau)
        cols = []
        for j in range(6):
            seed = [0.0] * 6
            seed[j] = 1.0
            try:
                cols.append(self._fmu.getDirectionalDerivative(self._vr_der, self._vr_known,
                                                               seed))
            except FMICallException as exc:
                raise PlantEvaluationError(
                    f"getDirectionalDerivative failed at x={list(x)}: {exc}") from None
        jac = np.array(cols).T
        return jac[:, :4], jac[:, 4:]
