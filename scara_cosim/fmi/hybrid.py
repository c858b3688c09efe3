"""Plant adapter, model-exchange side with events: the SR-800 FMU as a hybrid ODE for a variable-step solver."""

from __future__ import annotations

import ctypes
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from fmpy.fmi1 import FMICallException

from scara_cosim.model import PlantParameters

from .model_exchange import ModelExchangePlant, PlantEvaluationError

__all__ = ["N_INDICATORS", "HybridPlant"]

#: Event indicators of the FMU: one per joint (a sliding joint's signed velocity, or a
#: stuck joint's margin fc - |holding torque|), positive while the joint's mode holds.
N_INDICATORS = 2


class HybridPlant(ModelExchangePlant):
    """A model-exchange instance driven by a solver: derivatives, indicators and events.

    Between events a joint's friction mode is fixed, so the derivatives are smooth in
    the state and the torques. A solver locates where an indicator crosses zero from
    above and calls :meth:`handle_event` there; the FMU then decides the new modes
    (``fmi2NewDiscreteStates``) and may set a velocity to 0 (a joint sticking).

    FP acts from t = 0 (as for :class:`ModelExchangePlant`): the instance has no time
    events.

    Parameters
    ----------
    x0 : sequence of 4 floats
        Initial state ``[q1, q2, qd1, qd2]``.
    params : PlantParameters, optional
        Plant coefficients (friction included); nominal when omitted.
    fmu : str or Path, optional
        The FMU file.
    instance_name : str
        FMI instance name.
    """

    def __init__(self, x0: Sequence[float], params: PlantParameters | None = None,
                 fmu: str | Path | None = None, instance_name: str = "hybrid") -> None:
        super().__init__(x0, params, fmu, instance_name)
        self._z = np.zeros(N_INDICATORS)
        self._pz = self._z.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        self._tau = (ctypes.c_double * 2)()
        self._vr_tau_c = (ctypes.c_uint * 2)(*self._vr_tau)
        self.events = 0

    def restart(self, x0: Sequence[float], params: PlantParameters | None = None) -> None:
        """Reset and open again at x0 (:meth:`ModelExchangePlant.restart`); events from 0."""
        super().restart(x0, params)
        self.events = 0

    def _put_fast(self, t: float, x: Sequence[float], tau1: float, tau2: float) -> None:
        fmu = self._fmu
        self._x[0], self._x[1], self._x[2], self._x[3] = x[0], x[1], x[2], x[3]
        self._tau[0], self._tau[1] = tau1, tau2
        fmu.setTime(t)
        fmu.setContinuousStates(self._px, 4)
        fmu.fmi2SetReal(fmu.component, self._vr_tau_c, 2, self._tau)

    def evaluate(self, t: float, x: Sequence[float], tau1: float, tau2: float
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Derivatives ``[qd1, qd2, qdd1, qdd2]`` and event indicators at (t, x, tau).

        The arrays are the adapter's buffers: copy them to keep them.

        Raises
        ------
        PlantEvaluationError
            If the FMU rejects the state or torques (e.g. non-finite values).
        """
        try:
            self._put_fast(t, x, tau1, tau2)
            self._fmu.getDerivatives(self._pdx, 4)
            self._fmu.getEventIndicators(self._pz, N_INDICATORS)
        except FMICallException as exc:
            raise PlantEvaluationError(
                f"FMU rejected t={t}, x={list(x)}, tau=({tau1}, {tau2}): {exc}"
                f" ({self.last_message()})") from None
        return self._dx, self._z

    def handle_event(self, t: float, x: Sequence[float], tau1: float, tau2: float
                     ) -> tuple[np.ndarray, bool]:
        """Event iteration at a located switch: the FMU decides the friction modes.

        Returns
        -------
        x : ndarray, shape (4,)
            The state after the event (a joint that sticks has its velocity set to 0).
        changed : bool
            True when the FMU changed a continuous state.

        Raises
        ------
        PlantEvaluationError
            If the FMU fails the event iteration.
        """
        fmu = self._fmu
        changed = False
        try:
            fmu.enterEventMode()
            self._put_fast(t, x, tau1, tau2)
            while True:
                info = fmu.newDiscreteStates()
                changed = changed or info[3]
                if not info[0]:
                    break
            fmu.enterContinuousTimeMode()
            out = np.zeros(4)
            fmu.getContinuousStates(out.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), 4)
        except FMICallException as exc:
            raise PlantEvaluationError(
                f"event iteration failed at t={t}, x={list(x)}: {exc} ({self.last_message()})"
            ) from None
        self.events += 1
        return out, bool(changed)

    def completed_step(self) -> None:
        """Tell the FMU that the solver accepted a step (fmi2CompletedIntegratorStep)."""
        self._fmu.completedIntegratorStep()

