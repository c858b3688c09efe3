"""python-control systems of the closed loop: the plant FMU through model exchange, and the controllers.

The plant block is the FMU itself: its update function sets the FMU's continuous states
and torques and returns ``fmi2GetDerivatives``; its outputs are its states. The
controller blocks call the very controller objects the co-simulation uses
(:meth:`Controller.torque`, :meth:`Controller.state_derivative`). The two are joined by
``control.interconnect``. The loop is linearised at frozen time, so the reference row (the
12 signals of :data:`scara_cosim.model.trajectory.COLUMNS`) is the controller block's
parameter ``reference``, not an input: ``control.linearize`` then differences the states
alone (A is all the analysis reads), not 12 inputs besides, which would triple its cost
for the same A.

Coulomb friction ``fc sign(qd)`` is constant in a sliding mode, so it adds nothing to a
Jacobian; the FMU fixes each joint's mode when it is initialised (from the start
velocities), so a :class:`scara_cosim.fmi.model_exchange.ModelExchangePlant` is opened at the point
it is to be evaluated at, with every joint velocity nonzero. At ``qd_i = 0`` (stiction) the plant is not differentiable
and no linearisation exists.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path

import control
import numpy as np

from scara_cosim.control import Controller
from scara_cosim.fmi import ModelExchangePlant, model_exchange_plant
from scara_cosim.model import COLUMNS, INPUT_NAMES, STATE_NAMES, PlantParameters

from scara_cosim.analysis.settings import DIFFERENCE_STEP

__all__ = [
    "STATE_NAMES",
    "INPUT_NAMES",
    "REFERENCE_NAMES",
    "REFERENCE_PARAMETER",
    "plant_system",
    "controller_system",
    "closed_loop_system",
    "JacobianCheck",
    "check_plant_jacobian",
]

#: External inputs of the closed loop: one reference row.
REFERENCE_NAMES = tuple(COLUMNS)
#: The controller block's parameter that holds the (frozen) reference row.
REFERENCE_PARAMETER = "reference"


def plant_system(plant: ModelExchangePlant, name: str = "plant") -> control.NonlinearIOSystem:
    """The FMU as a ``control.nlsys`` block: inputs tau1, tau2; states = outputs q, qd.

    Parameters
    ----------
    plant : ModelExchangePlant
        An open model-exchange instance (kept open as long as the block is used).
    name : str
        Block name.
    """
    def updfcn(t, x, u, params):
        return plant.derivatives(t, x, u)

    def outfcn(t, x, u, params):
        return np.asarray(x, dtype=float)

    return control.nlsys(updfcn, outfcn, inputs=list(INPUT_NAMES), outputs=list(STATE_NAMES),
                         states=list(STATE_NAMES), name=name)


def controller_system(controller: Controller, name: str | None = None
                      ) -> control.NonlinearIOSystem:
    """A controller object as a ``control.nlsys`` block.

    Inputs are the plant outputs ``q1, q2, qd1, qd2``; the reference row (the 12 signals
    of :data:`REFERENCE_NAMES`) is the parameter :data:`REFERENCE_PARAMETER`, zeros
    unless given; outputs ``tau1, tau2``; states the controller's internal states (the
    integral of the error for the sliding-mode laws). The block calls ``controller``
    itself, so it is exactly the law the co-simulation runs.
    """
    n = controller.n_states
    name = name or f"ctrl_{controller.name}".replace("-", "_")

    def updfcn(t, x, u, params):
        return np.array(controller.state_derivative(t, x, u, params[REFERENCE_PARAMETER]),
                        dtype=float)

    def outfcn(t, x, u, params):
        return np.array(controller.torque(t, x, u, params[REFERENCE_PARAMETER]),
                        dtype=float)

    signals = {"inputs": list(STATE_NAMES), "outputs": list(INPUT_NAMES), "name": name,
               "params": {REFERENCE_PARAMETER: np.zeros(len(REFERENCE_NAMES))}}
    if n == 0:
        # A static law: python-control wants no update function and no states at all.
        return control.nlsys(None, outfcn, **signals)
    return control.nlsys(updfcn, outfcn, states=[f"z{i + 1}" for i in range(n)], **signals)


def closed_loop_system(plant: ModelExchangePlant, controller: Controller
                       ) -> control.InterconnectedSystem:
    """Plant and controller joined by signal name, with no external input.

    States are the plant's ``q1, q2, qd1, qd2`` followed by the controller's; outputs
    are the plant states and the torques. The reference row is the parameter
    :data:`REFERENCE_PARAMETER` (``params=`` of ``control.linearize`` and the like).
    """
    ctrl = controller_system(controller)
    return control.interconnect(
        [plant_system(plant), ctrl], inputs=0,
        outlist=list(STATE_NAMES + INPUT_NAMES), outputs=list(STATE_NAMES + INPUT_NAMES),
        name=f"loop_{ctrl.name}")


@dataclasses.dataclass(frozen=True)
class JacobianCheck:
    """python-control's numerical plant Jacobian against the FMU's analytic one.

    Attributes
    ----------
    a_linearize, b_linearize : ndarray
        From ``control.linearize`` of :func:`plant_system`.
    a_fmu, b_fmu : ndarray
        From the FMU's directional derivatives.
    max_abs_error : float
        Largest entry-wise difference.
    max_rel_error : float
        Largest difference scaled by ``max(1, |analytic row|)``.
    """

    a_linearize: np.ndarray
    b_linearize: np.ndarray
    a_fmu: np.ndarray
    b_fmu: np.ndarray
    max_abs_error: float
    max_rel_error: float


def check_plant_jacobian(x0: Sequence[float], tau0: Sequence[float],
                         params: PlantParameters | None = None,
                         eps: float = DIFFERENCE_STEP,
                         fmu: str | Path | None = None) -> JacobianCheck:
    """Compare ``control.linearize`` of the plant block with the FMU's analytic Jacobian.

    Parameters
    ----------
    x0 : sequence of 4 floats
        State; both joint velocities must be nonzero (a definite sliding mode).
    tau0 : sequence of 2 floats
        Torques.
    params : PlantParameters, optional
        Plant coefficients; nominal when omitted.
    eps : float
        Forward-difference step of ``control.linearize``.
    fmu : str or Path, optional
        The FMU file.

    Raises
    ------
    ValueError
        If a joint velocity is zero (the Jacobian does not exist there).
    """
    if any(v == 0.0 or not math.isfinite(v) for v in x0[2:4]):
        raise ValueError(f"joint velocities {list(x0[2:4])} must be nonzero and finite")
    with model_exchange_plant(x0, params, fmu) as plant:
        lin = control.linearize(plant_system(plant), np.asarray(x0, float),
                                np.asarray(tau0, float), eps=eps)
        a_fmu, b_fmu = plant.directional_jacobian(0.0, x0, tau0)
    ab_lin = np.hstack((lin.A, lin.B))
    ab_fmu = np.hstack((a_fmu, b_fmu))
    diff = np.abs(ab_lin - ab_fmu)
    scale = np.maximum(1.0, np.abs(ab_fmu).max(axis=1, keepdims=True))
    return JacobianCheck(np.asarray(lin.A), np.asarray(lin.B), a_fmu, b_fmu,
                         float(diff.max()), float((diff / scale).max()))
