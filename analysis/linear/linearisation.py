"""Frozen-time poles of each closed loop, linearised by python-control at points of the flower.

At a point ``t_i`` of the reference the state is put on the reference (``q = q_d``,
``qd = qd_d``, controller integral states 0, so ``s = 0`` for the sliding-mode laws) and
the inputs are the reference row. The point is not an equilibrium: ``control.linearize``
still returns the Jacobian A there, and its eigenvalues are *frozen-time* poles. They
describe the loop exactly where the error dynamics are linear and time-invariant in the
state's own coordinates (inverse dynamics, joint-space SMCD with the exact model); in
general they are a local indication, not a proof of stability of the time-varying loop.

Coulomb friction ``fc sign(qd)`` is constant in each sliding mode and has zero
derivative, so it is absent from A; points where a reference joint velocity is near 0
(stiction, no linearisation) are avoided by shifting the sample.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from scara_cosim.control import CONTROLLERS, Controller, make_controller
from scara_cosim.fmi import model_exchange_plant, resolve_fmu
from scara_cosim.model import FlowerTrajectory, PlantParameters, nominal_parameters
from scara_cosim.model.trajectory import Q1D, Q1D_DOT, Q2D, Q2D_DOT

from scara_cosim.analysis.linear.differences import jacobians
from scara_cosim.analysis.settings import DIFFERENCE_STEP, RICHARDSON

# python-control (2.6 s to import, pyplot and scipy.signal with it) loads in the functions
# that call it: the result types here travel to the process that draws the figures, and
# unpickling them there must not load it.

__all__ = [
    "ANALYSED_CONTROLLERS",
    "LinearisationPoint",
    "PointPoles",
    "ControllerPoles",
    "flower_period",
    "linearisation_points",
    "closed_loop_matrix",
    "jacobians",
    "point_poles",
    "controller_poles",
    "nominal_poles",
]

#: Controllers analysed by default: every registered one, in the registry's order (the
#: paper's four, then the variants), so that a controller added there is analysed too.
ANALYSED_CONTROLLERS = tuple(CONTROLLERS)


@dataclasses.dataclass(frozen=True)
class LinearisationPoint:
    """A point of the reference where the loop is linearised.

    Attributes
    ----------
    t : float
        Time on the flower in s.
    reference : ndarray, shape (12,)
        The reference row there (the closed loop's input).
    """

    t: float
    reference: np.ndarray

    def plant_state(self) -> np.ndarray:
        """``[q1d, q2d, q1d_dot, q2d_dot]``: the plant state on the reference."""
        r = self.reference
        return np.array([r[Q1D], r[Q2D], r[Q1D_DOT], r[Q2D_DOT]])


@dataclasses.dataclass(frozen=True)
class PointPoles:
    """Poles of the linearised loop at one point.

    Attributes
    ----------
    t : float
        Time of the point in s.
    poles : ndarray of complex
        Eigenvalues of A, sorted by real part.
    damping, wn : ndarray
        Damping ratio and natural frequency (rad/s) of each pole, as ``control.damp``.
    a_matrix : ndarray
        The linearised A.
    """

    t: float
    poles: np.ndarray
    damping: np.ndarray
    wn: np.ndarray
    a_matrix: np.ndarray

    @property
    def max_real(self) -> float:
        """Largest real part (>= 0 means not asymptotically stable at this point)."""
        return float(np.max(self.poles.real))

    @property
    def slowest(self) -> complex:
        """The pole closest to the imaginary axis (largest real part)."""
        return complex(self.poles[int(np.argmax(self.poles.real))])

    @property
    def least_damped(self) -> complex:
        """The pole of smallest damping ratio (ties, e.g. all real, go to the slowest)."""
        order = np.lexsort((-self.poles.real, np.round(self.damping, 12)))
        return complex(self.poles[int(order[0])])

    @property
    def min_damping(self) -> float:
        """Smallest damping ratio at this point."""
        return float(np.min(self.damping))


@dataclasses.dataclass(frozen=True)
class ControllerPoles:
    """Frozen-time poles of one controller's loop at every linearisation point.

    Attributes
    ----------
    controller : str
        Registry name.
    fp : float
        Inertia factor of the plant (the controller keeps its own, nominal model).
    points : tuple of PointPoles
    eps : float
        Forward-difference step the A matrices were computed with.
    richardson : bool
        Whether they combine the steps eps and eps/2 (see :func:`closed_loop_matrix`).
    """

    controller: str
    fp: float
    points: tuple[PointPoles, ...]
    eps: float = DIFFERENCE_STEP
    richardson: bool = RICHARDSON

    @property
    def max_real(self) -> float:
        """Largest real part over all points."""
        return max(p.max_real for p in self.points)

    @property
    def slowest(self) -> tuple[float, complex]:
        """(t, pole) of the slowest pole over all points."""
        p = max(self.points, key=lambda pp: pp.max_real)
        return p.t, p.slowest

    @property
    def least_damped(self) -> tuple[float, complex, float]:
        """(t, pole, damping ratio) of the least damped pole over all points."""
        p = min(self.points, key=lambda pp: (round(pp.min_damping, 12), -pp.max_real))
        return p.t, p.least_damped, p.min_damping

    def all_poles(self) -> np.ndarray:
        """Every pole of every point, concatenated."""
        return np.concatenate([p.poles for p in self.points])


def flower_period(trajectory: FlowerTrajectory | None = None) -> float:
    """Time after which the flower repeats, ``2 pi / gcd``-free form ``2 pi / w_turn`` in s.

    The default flower has ``w_petal = 5 w_turn``, so one turn holds all five petals.
    """
    traj = FlowerTrajectory() if trajectory is None else trajectory
    return 2.0 * math.pi / traj.w_turn


def linearisation_points(n: int = 24, params: PlantParameters | None = None,
                         trajectory: FlowerTrajectory | None = None,
                         min_speed: float = 2e-3, shift: float | None = None,
                         floor: float = 1e-4) -> tuple[LinearisationPoint, ...]:
    """``n`` points spread over one period of the flower, all with moving joints.

    The nominal times are ``(i + 1/2) T / n``; where ``|qd_d|`` of a joint is below
    ``min_speed`` the sample moves by multiples of ``shift``, alternately later and
    earlier, up to half an interval, until both joints move, because
    at a zero velocity the plant is stuck (stiction) and has no linearisation.

    Parameters
    ----------
    n : int
        Number of points (>= 1).
    params : PlantParameters, optional
        Link lengths for the inverse kinematics; nominal when omitted.
    trajectory : FlowerTrajectory, optional
        The reference; the paper's flower when omitted.
    min_speed : float
        Smallest accepted reference joint speed in rad/s (the flower's peaks are about
        0.06 and 0.11 rad/s).
    shift : float, optional
        Step of the shift in s; ``T / (40 n)`` when omitted.
    floor : float
        Where no sample within half an interval reaches ``min_speed`` (joint 1 creeps
        below 2e-3 rad/s for about 4 s near t = 64 s), the fastest one is kept if both
        speeds are at least ``floor``; still 1000 times the finite-difference step, so
        the friction mode cannot flip during the linearisation.

    Raises
    ------
    ValueError
        If ``n < 1`` or no sample within half an interval has both speeds >= ``floor``.

    See Also
    --------
    controller_poles : the closed loop's poles at these points.

    Examples
    --------
    >>> from scara_cosim.analysis import linearisation_points
    >>> points = linearisation_points(4)
    >>> len(points), round(points[0].t, 4)
    (4, 15.708)
    """
    if n < 1:
        raise ValueError(f"n={n!r} must be >= 1")
    params = nominal_parameters() if params is None else params
    traj = FlowerTrajectory() if trajectory is None else trajectory
    period = flower_period(traj)
    step = period / (40.0 * n) if shift is None else float(shift)
    n_try = int(0.5 * period / n / step)
    out = []
    for i in range(n):
        t0 = (i + 0.5) * period / n
        speed, t, row = _fastest_near(traj, params, t0, step, n_try, min_speed)
        if speed < floor:
            raise ValueError(f"no sample near t={t0:.3f} s has both joint speeds >= "
                             f"{floor} rad/s")
        out.append(LinearisationPoint(t=float(t), reference=row))
    return tuple(out)


def _fastest_near(traj: FlowerTrajectory, params: PlantParameters, t0: float, step: float,
                  n_try: int, min_speed: float) -> tuple[float, float, np.ndarray | None]:
    """(slower joint's speed, t, row) of the first sample with both joints at min_speed.

    Tries t0, then t0 + step, t0 - step, t0 + 2 step, ... up to ``n_try`` steps either
    way; without such a sample, the one whose slower joint is fastest.
    """
    best = (-1.0, t0, None)
    for k in range(2 * n_try + 1):
        t = t0 + step * ((k + 1) // 2) * (1 if k % 2 else -1)
        row = traj.reference_row(t, params)
        speed = min(abs(row[Q1D_DOT]), abs(row[Q2D_DOT]))
        if speed > best[0]:
            best = (speed, t, row)
        if speed >= min_speed:
            break
    return best


def closed_loop_matrix(controller: Controller, point: LinearisationPoint,
                       plant_params: PlantParameters | None = None, *,
                       fmu: str | Path | None = None, eps: float = DIFFERENCE_STEP,
                       richardson: bool = RICHARDSON) -> np.ndarray:
    """A matrix of ``control.linearize`` of the interconnected loop at one point.

    Parameters
    ----------
    controller : Controller
        The law (its own model stays as built, normally nominal).
    point : LinearisationPoint
        Where to linearise; the controller states are 0 there.
    plant_params : PlantParameters, optional
        The plant's coefficients (FP included); nominal when omitted.
    fmu : str or Path, optional
        The FMU file; resolve it once with :func:`scara_cosim.fmi.build.fmu_path` when calling
        this many times.
    eps : float
        Forward-difference step of ``control.linearize``.
    richardson : bool
        Combine the steps ``eps`` and ``eps/2`` as ``2 A(eps/2) - A(eps)``. The reaching
        law ``s/(|s| + beta)`` has a kink in its curvature at s = 0, where every point
        sits, so a plain forward difference is off by ``li eps / beta`` relative (1e-4 at
        eps = 1e-6); the extrapolation removes that first-order error. The defaults are
        :mod:`scara_cosim.analysis.settings`.

    Returns
    -------
    ndarray, shape (4 + n_states, 4 + n_states)
    """
    from scara_cosim.analysis.linear.closed_loop import REFERENCE_PARAMETER, closed_loop_system

    x0 = np.concatenate((point.plant_state(), controller.initial_state()))
    frozen = {REFERENCE_PARAMETER: np.asarray(point.reference, dtype=float)}
    # A reused instance, reset and opened at the point: a new one per point would
    # load the FMU's library again every time, for the same numbers.
    with model_exchange_plant(point.plant_state(), plant_params, fmu) as plant:
        loop = closed_loop_system(plant, controller)
        return jacobians(loop, x0, None, point.t, frozen, eps, richardson)[0]


def point_poles(a_matrix: np.ndarray, t: float) -> PointPoles:
    """Poles, damping ratios and natural frequencies of one A matrix via ``control.damp``."""
    import control

    sys = control.ss(a_matrix, np.zeros((a_matrix.shape[0], 1)),
                     np.zeros((1, a_matrix.shape[0])), 0.0)
    wn, damping, poles = control.damp(sys, doprint=False)
    order = np.lexsort((np.imag(poles), np.real(poles)))
    return PointPoles(t=float(t), poles=np.asarray(poles, complex)[order],
                      damping=np.asarray(damping, float)[order],
                      wn=np.asarray(wn, float)[order], a_matrix=np.array(a_matrix))


def controller_poles(controller: Controller | str,
                     points: Sequence[LinearisationPoint] | None = None,
                     plant_params: PlantParameters | None = None, *,
                     fmu: str | Path | None = None, eps: float = DIFFERENCE_STEP,
                     richardson: bool = RICHARDSON) -> ControllerPoles:
    """Frozen-time poles of one loop at every point.

    Parameters
    ----------
    controller : Controller or str
        The law, or a registry name (built with the paper's gains and nominal model),
        or a controller FMU (:class:`scara_cosim.sim.FmuController`), linearised from
        the outside (:mod:`scara_cosim.analysis.linear.fmu_law`).
    points : sequence of LinearisationPoint, optional
        :func:`linearisation_points` (24 points) when omitted.
    plant_params : PlantParameters, optional
        Plant coefficients, e.g. with a perturbed FP; nominal when omitted.
    fmu, eps, richardson
        As :func:`closed_loop_matrix`.

    See Also
    --------
    linearisation_points : where the loop is linearised.
    nominal_poles : the poles of every analysed controller.
    scara_cosim.analysis.linear.linear_stability_limit : the FP at which a pole crosses.

    Examples
    --------
    >>> from scara_cosim.analysis import controller_poles, linearisation_points
    >>> poles = controller_poles("pd", linearisation_points(4))
    >>> len(poles.points), poles.fp
    (4, 1.0)
    >>> bool((poles.points[0].poles.real < 0).all())
    True
    """
    ctrl = make_controller(controller) if isinstance(controller, str) else controller
    pts = linearisation_points() if points is None else tuple(points)
    fmu = resolve_fmu(fmu)
    params = nominal_parameters() if plant_params is None else plant_params
    if ctrl.fmu_law() is not None:
        res = _fmu_poles(ctrl, pts, params, fmu, eps, richardson)
    else:
        res = tuple(point_poles(closed_loop_matrix(ctrl, p, params, fmu=fmu, eps=eps,
                                                   richardson=richardson), p.t) for p in pts)
    return ControllerPoles(controller=ctrl.name, fp=float(params.FP), points=res,
                           eps=float(eps), richardson=bool(richardson))


def _fmu_poles(controller: Controller, points: Sequence[LinearisationPoint],
               params: PlantParameters, fmu, eps: float, richardson: bool
               ) -> tuple[PointPoles, ...]:
    """A controller FMU's poles: its law probed from the outside, the continuous loop
    its forward-Euler reading (:mod:`scara_cosim.analysis.linear.fmu_law`)."""
    from scara_cosim.analysis.linear.fmu_law import FmuLawProbe, fmu_loop_systems

    with FmuLawProbe(controller, eps=eps, richardson=richardson) as probe:
        return tuple(point_poles(fmu_loop_systems(probe, p, params, fmu=fmu).continuous(), p.t)
                     for p in points)


def nominal_poles(controllers: Sequence[str] = ANALYSED_CONTROLLERS,
                  points: Sequence[LinearisationPoint] | None = None, *,
                  fmu: str | Path | None = None) -> dict[str, ControllerPoles]:
    """:func:`controller_poles` of each named controller with the nominal plant."""
    pts = linearisation_points() if points is None else tuple(points)
    fmu = resolve_fmu(fmu)
    return {name: controller_poles(name, pts, fmu=fmu) for name in controllers}
