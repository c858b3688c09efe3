"""A controller FMU's law linearised from the outside: its torques' Jacobian and its one-step map, realised as (F, G, H, D).

The master sees a co-simulation controller FMU as a discrete-time system at its step dt,

    z_{k+1} = F z_k + G x_k,    tau_k = H z_k + D x_k,

where x is the plant state (the FMU's inputs are the plant's measured outputs, a function
of x, and the frozen reference row) and z whatever the FMU carries from one step to the
next. z is inside the FMU: FMI gives no vector of it, only an opaque saved state. Its
effect is what can be measured, and it is measured from one saved state (so it needs
``canGetAndSetFMUstate``): the torques at the point and after each of
:data:`MARKOV_STEPS` steps, once with x as it is and once with each entry of x moved by
the analysis's difference step at the first step only. Those are the Markov parameters
``D, H G, H F G, ...``; the Ho-Kalman realisation (an SVD of their Hankel matrix) turns
them into (F, G, H, D) of the smallest order that reproduces them. Every closed-loop pole
is invariant under the choice of basis of z, so the realisation's basis does not matter.
What it cannot see is a mode of the FMU that neither the inputs move nor the torques
show: it would still be a pole of the loop, and no measurement from the outside finds it.

D comes from the FMU's directional derivatives when it provides them, else from the same
differences (the laws' step and Richardson extrapolation, :mod:`scara_cosim.analysis.settings`).
A stateless law has every Markov parameter after D zero: order 0.

The continuous loop reads the map at the study's dt as the master reads a Python law:
the master steps a law's states by forward Euler, ``z_{k+1} = z_k + dt f``, so the
continuous law of an FMU is ``z' = (F - I)/dt z + G/dt x``, exact for an FMU that
integrates its states that way too and an O(dt) reading of any other.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from scara_cosim.fmi.controller_probe import ControllerProbe
from scara_cosim.model import PlantParameters, forward_kinematics, nominal_parameters
from scara_cosim.model.controller_interface import MEASURED_NAMES
from scara_cosim.model.trajectory import COLUMN_INDEX

from scara_cosim.analysis.sampled.discrete import LoopSystems
from scara_cosim.analysis.settings import DIFFERENCE_STEP, RICHARDSON

__all__ = ["MARKOV_STEPS", "RANK_RTOL", "SteppedLaw", "FmuLawProbe", "fmu_inputs",
           "realise", "is_fmu_controller", "fmu_loop_systems"]

#: Steps of each step response: the Hankel matrix has MARKOV_STEPS // 2 block rows, so
#: the realisation finds up to 2 * (MARKOV_STEPS // 2) states (two torques each).
MARKOV_STEPS = 8
#: A singular value of the Hankel matrix below this fraction of the largest Markov
#: parameter is rounding, not a state.
RANK_RTOL = 1e-6


def is_fmu_controller(controller) -> bool:
    """Whether ``controller`` is a controller FMU (its law is not in Python)."""
    return controller.fmu_law() is not None


def fmu_inputs(conversions, x: np.ndarray, reference: np.ndarray,
               params: PlantParameters) -> list[float]:
    """The FMU's inputs as the master sets them for plant state x, one per conversion of
    its wiring (:class:`~scara_cosim.fmi.variable_map.Wiring`'s ``inputs``): q and qd from
    x, the tool position from q (the link lengths of ``params``), the rest from the
    reference row, each then converted by its map entry as the loops convert it."""
    q = np.asarray(x[:2], dtype=float)
    measured = dict(zip(MEASURED_NAMES, (*x[:4], *forward_kinematics(q, params))))
    return [c.apply(float(measured[c.source]) if c.source in measured
                    else float(reference[COLUMN_INDEX[c.source]]))
            for c in conversions]


def realise(markov: list[np.ndarray], scale: float) -> tuple[np.ndarray, ...]:
    """(F, G, H) of the Ho-Kalman realisation of ``markov`` = [H G, H F G, ...].

    Singular values of the Hankel matrix below ``RANK_RTOL * scale`` are dropped; with
    none left the law has no state (F, G, H of order 0).
    """
    m, n = markov[0].shape
    rows = len(markov) // 2
    hankel = np.block([[markov[i + j] for j in range(rows)] for i in range(rows)])
    shifted = np.block([[markov[i + j + 1] for j in range(rows)] for i in range(rows)])
    u, s, vt = np.linalg.svd(hankel)
    order = int(np.sum(s > RANK_RTOL * scale))
    if order == 0:
        return np.zeros((0, 0)), np.zeros((0, n)), np.zeros((m, 0))
    root = np.sqrt(s[:order])
    observe = u[:, :order] * root                  # O = U S^1/2
    reach = root[:, None] * vt[:order]             # C = S^1/2 V^T
    f = np.linalg.pinv(observe) @ shifted @ np.linalg.pinv(reach)
    return f, reach[:, :n], observe[:m]


def _differences(respond, n: int, eps: float, richardson: bool) -> np.ndarray:
    """d(response)/dx_i for i < n, each response an array, by forward differences of
    step ``eps`` (with ``2 J(eps/2) - J(eps)`` when ``richardson``)."""
    base = respond(None, 0.0)

    def at(h: float) -> np.ndarray:
        return np.stack([(respond(i, h) - base) / h for i in range(n)], axis=-1)

    return 2.0 * at(eps / 2.0) - at(eps) if richardson else at(eps)


@dataclasses.dataclass(eq=False)
class SteppedLaw:
    """One point's law as the master steps it: ``(F, G, H, D)`` at any dt, probed on
    first use and kept. It travels to other processes with the dts probed so far only.
    """

    t: float
    d: np.ndarray
    probe: FmuLawProbe | None
    point: int
    x0: np.ndarray
    reference: np.ndarray
    found: dict = dataclasses.field(default_factory=dict)

    def __call__(self, dt: float) -> tuple[np.ndarray, ...]:
        dt = float(dt)
        if dt not in self.found:
            if self.probe is None or self.probe.closed:
                raise ValueError(f"the controller FMU's law at t={self.t} was probed at dt "
                                 f"{sorted(self.found)}, not at dt={dt!r}: probe it where "
                                 "the FMU is open")
            self.found[dt] = self.probe.step_map(self, dt)
        return self.found[dt]

    def __getstate__(self) -> dict:
        return {**self.__dict__, "probe": None}  # an open FMU does not travel


class FmuLawProbe:
    """A controller FMU's law at the analysis's points (:class:`SteppedLaw` each), from
    one instance of it; use it as a context manager (it closes the FMU).

    Parameters
    ----------
    controller : FmuController
    params : PlantParameters, optional
        The link lengths the tool position is computed with; nominal when omitted.
    eps, richardson
        The difference step and extrapolation (:mod:`scara_cosim.analysis.settings`).
    directional : bool
        Take D from the FMU's directional derivatives when it provides them.
    """

    def __init__(self, controller, params: PlantParameters | None = None, *,
                 eps: float = DIFFERENCE_STEP, richardson: bool = RICHARDSON,
                 directional: bool = True) -> None:
        self.controller = controller
        self.params = nominal_parameters() if params is None else params
        self.eps, self.richardson = float(eps), bool(richardson)
        self.conversions = controller.description.wiring.inputs
        self.probe = ControllerProbe(controller.description, controller.parameter_values(),
                                     shown_as=controller.name)
        caps = self.probe.capabilities
        self.directional = bool(directional and caps.directional)
        self.closed = False
        if not caps.snapshot:
            self.probe.close()
            raise ValueError(f"controller FMU {controller.name} cannot be linearised: "
                             f"{caps.missing}")

    def _inputs(self, law: SteppedLaw, i: int | None, h: float) -> list[float]:
        x = np.array(law.x0, dtype=float)
        if i is not None:
            x[i] = x[i] + h  # as control.linearize moves a state: x0 + dx
        return fmu_inputs(self.conversions, x, law.reference, self.params)

    def _output_jacobian(self, point: int, law: SteppedLaw) -> np.ndarray:
        """D = d tau / d x: from the directional derivatives through the inputs' own
        derivative in x (q, qd one to one, the tool position by the kinematics), or by
        differences."""
        if not self.directional:
            return _differences(lambda i, h: self.probe.torques(point, self._inputs(law, i, h)),
                                law.x0.size, self.eps, self.richardson)
        du_dx = _differences(lambda i, h: np.array(self._inputs(law, i, h)), law.x0.size,
                             self.eps, self.richardson)
        return self.probe.output_jacobian(point, self._inputs(law, None, 0.0)) @ du_dx

    def at(self, t: float, x0: np.ndarray, reference: np.ndarray) -> SteppedLaw:
        """The law at the point (time t, plant state x0, reference row), saved there."""
        point = self.probe.save_point(t)
        law = SteppedLaw(float(t), np.zeros(0), self, point, np.asarray(x0, dtype=float),
                         np.asarray(reference, dtype=float))
        law.d = self._output_jacobian(point, law)
        return law

    def torques(self, law: SteppedLaw) -> np.ndarray:
        """The torques at the law's point (its plant state and reference)."""
        return self.probe.torques(law.point, self._inputs(law, None, 0.0))

    def step_map(self, law: SteppedLaw, dt: float) -> tuple[np.ndarray, ...]:
        """(F, G, H, D) of the law stepped at ``dt`` (the module's realisation)."""
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt={dt!r} must be finite and > 0")
        later = self._inputs(law, None, 0.0)
        jac = _differences(
            lambda i, h: self.probe.responses(law.point, self._inputs(law, i, h), later, dt,
                                              MARKOV_STEPS),
            law.x0.size, self.eps, self.richardson)          # (steps + 1, 2, n)
        markov = [jac[k] for k in range(1, MARKOV_STEPS + 1)]
        scale = max(float(np.max(np.abs(jac))), np.finfo(float).tiny)
        f, g, h = realise(markov, scale)
        return f, g, h, law.d

    def close(self) -> None:
        """Close the FMU; the laws keep the dts probed so far."""
        self.closed = True
        self.probe.close()

    def __enter__(self) -> FmuLawProbe:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def fmu_loop_systems(probe: FmuLawProbe, point, plant_params: PlantParameters | None = None,
                     *, fmu=None, dt: float | None = None) -> LoopSystems:
    """The plant's and the FMU law's Jacobians at one point, as
    :func:`~scara_cosim.analysis.sampled.loops.loop_systems` gives a Python law's: the
    continuous law read from the map at ``dt`` (the study's, ``DEFAULT_DT``, when
    omitted), the law at any other dt stepped by the FMU itself (``stepped``)."""
    from scara_cosim.fmi import model_exchange_plant
    from scara_cosim.sim import DEFAULT_DT

    from scara_cosim.analysis.linear.closed_loop import plant_system
    from scara_cosim.analysis.linear.differences import jacobians

    step = DEFAULT_DT if dt is None else float(dt)
    x0 = point.plant_state()
    law = probe.at(point.t, x0, point.reference)
    tau0 = probe.torques(law)
    f, g, h, d = law(step)
    fz, fx = (f - np.eye(f.shape[0])) / step, g / step
    with model_exchange_plant(x0, plant_params, fmu) as plant:
        a, b, _, _ = jacobians(plant_system(plant), x0, tau0, point.t, None, probe.eps,
                               probe.richardson)
    return LoopSystems(float(point.t), a, b, d, h, fx, fz, stepped=law)
