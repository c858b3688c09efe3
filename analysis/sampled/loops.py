"""Each loop as the master samples it: the systems linearised at the flower's points, discrete poles, dt limit, margins.

The plant block is the FMU through model exchange and the law block the co-simulation's
own controller object (:mod:`scara_cosim.analysis.linear.closed_loop`); here each is linearised on its own
with ``control.linearize`` (the same step and Richardson extrapolation as the continuous
loop's A), so that the plant can be discretised with ZOH and the law stepped as the
master steps it (:mod:`scara_cosim.analysis.sampled.discrete`).
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from scara_cosim.control import Controller
from scara_cosim.fmi import model_exchange_plant
from scara_cosim.model import PlantParameters, nominal_parameters

from scara_cosim.analysis.linear.linearisation import LinearisationPoint, jacobians
from scara_cosim.analysis.numbers import finite_or_none
from scara_cosim.analysis.sampled.discrete import (Limit, LoopSystems, Margins, dt_limit, first_unstable,
                           frequency_points, loop_margins, margin_frequencies, spectral_radius)
from scara_cosim.analysis.settings import DIFFERENCE_STEP, RICHARDSON

__all__ = ["DT_RANGE", "DT_SCAN", "DT_RTOL", "RESPONSE_POINTS", "loop_systems", "loops_at", "WorstMargins",
           "worst_margins", "JointLoopResponse", "SampledAtDt", "SampledResult", "worst_radius",
           "loop_dt_limit", "analyse_sampled", "sampled_fp_limit"]

#: The sample times the dt limit is searched over, s.
DT_RANGE = (1e-5, 2.0)
#: Points of the log scan of the radius against dt (the figure, and the limit's bracket).
DT_SCAN = 41
#: Width of the dt limit's final bracket, relative to the limit.
DT_RTOL = 1e-3
#: Frequencies of the joint loop's Bode and Nyquist plots.
RESPONSE_POINTS = 400


def loop_systems(controller: Controller, point: LinearisationPoint,
                plant_params: PlantParameters | None = None, *, fmu: str | Path | None = None,
                eps: float = DIFFERENCE_STEP, richardson: bool = RICHARDSON) -> LoopSystems:
    """The plant's and the law's Jacobians at one point (states on the reference, law's
    states 0, torques the law's there)."""
    from scara_cosim.analysis.linear.closed_loop import REFERENCE_PARAMETER, controller_system, plant_system

    x0 = point.plant_state()
    z0 = controller.initial_state()
    reference = np.asarray(point.reference, dtype=float)
    tau0 = np.array(controller.torque(point.t, z0, x0, reference), dtype=float)
    law = controller_system(controller)
    fz, fx, kz, kx = jacobians(law, z0, x0, point.t, {REFERENCE_PARAMETER: reference}, eps,
                               richardson)
    n_z = controller.n_states
    if n_z == 0:  # python-control's static block has no A, B, C of the law's own
        fz, fx, kz = np.zeros((0, 0)), np.zeros((0, x0.size)), np.zeros((tau0.size, 0))
    with model_exchange_plant(x0, plant_params, fmu) as plant:
        a, b, _, _ = jacobians(plant_system(plant), x0, tau0, point.t, None, eps, richardson)
    return LoopSystems(float(point.t), a, b, kx, kz, fx, fz)


@contextlib.contextmanager
def loops_at(controller: Controller, points: Sequence[LinearisationPoint],
             plant_params: PlantParameters | None = None, *, fmu: str | Path | None = None
             ) -> Iterator[tuple[LoopSystems, ...]]:
    """:func:`loop_systems` at every point, for a law in Python or a controller FMU: an
    FMU's law (:mod:`scara_cosim.analysis.linear.fmu_law`) is probed from one instance of
    it, open while the block runs, so that its systems step it at any dt there.

    Raises
    ------
    ValueError
        For a controller FMU that cannot be probed (the message names what it lacks).
    """
    from scara_cosim.analysis.linear.fmu_law import FmuLawProbe, fmu_loop_systems, is_fmu_controller

    if not is_fmu_controller(controller):
        yield tuple(loop_systems(controller, p, plant_params, fmu=fmu) for p in points)
        return
    with FmuLawProbe(controller) as probe:
        yield tuple(fmu_loop_systems(probe, p, plant_params, fmu=fmu) for p in points)


@dataclasses.dataclass(frozen=True)
class WorstMargins:
    """The smallest of each margin over the points, and where each was smallest.

    ``gain`` and ``phase`` are per torque (loop at a time); ``t_gain``, ``t_phase`` and
    ``t_disk`` are the times of the points.
    """

    gain: tuple[float, ...]
    t_gain: tuple[float, ...]
    phase: tuple[float, ...]
    t_phase: tuple[float, ...]
    disk: float
    disk_gain_db: float
    disk_phase_deg: float
    t_disk: float

    def to_dict(self) -> dict:
        return {k: finite_or_none(v) for k, v in dataclasses.asdict(self).items()}


def worst_margins(margins: Sequence[Margins], times: Sequence[float]) -> WorstMargins:
    """The worst of every margin over the points (``margins[i]`` at ``times[i]``)."""
    pairs = list(zip(margins, times))
    n = len(margins[0].gain)
    gains = [min(pairs, key=lambda p: p[0].gain[i]) for i in range(n)]
    phases = [min(pairs, key=lambda p: p[0].phase[i]) for i in range(n)]
    disk, t_disk = min(pairs, key=lambda p: p[0].disk)
    return WorstMargins(tuple(m.gain[i] for i, (m, _) in enumerate(gains)),
                        tuple(t for _, t in gains),
                        tuple(m.phase[i] for i, (m, _) in enumerate(phases)),
                        tuple(t for _, t in phases), disk.disk, disk.disk_gain_db,
                        disk.disk_phase_deg, float(t_disk))


@dataclasses.dataclass(frozen=True)
class JointLoopResponse:
    """The frequency response of one joint's loop (the other closed) at one point, for
    the Bode and Nyquist plots."""

    joint: int
    t: float
    dt: float
    omega: np.ndarray
    response: np.ndarray
    margins: Margins


@dataclasses.dataclass(frozen=True)
class SampledAtDt:
    """One loop sampled at one dt, at every point.

    Attributes
    ----------
    dt : float
    radius : float
        Largest |z| over the points (< 1: stable at every point).
    poles : tuple of ndarray, or None
        Per point, the discrete poles z sorted by |z|, then angle (kept for the nominal
        plant only).
    margins : WorstMargins or None
        When margins were asked for.
    """

    dt: float
    radius: float
    poles: tuple[np.ndarray, ...] | None
    margins: WorstMargins | None


@dataclasses.dataclass(frozen=True)
class SampledResult:
    """One loop's sampled analysis with the plant's FP: per dt, and for the nominal
    plant the dt limit, the radius against dt and one joint loop's response."""

    controller: str
    fp: float
    times: tuple[float, ...]
    at: tuple[SampledAtDt, ...]
    dt_limit: Limit | None = None
    dt_scan: tuple[np.ndarray, np.ndarray] | None = None
    joint_loop: JointLoopResponse | None = None
    systems: tuple[LoopSystems, ...] | None = None


def _sorted_z(z: np.ndarray) -> np.ndarray:
    return z[np.lexsort((np.angle(z), np.abs(z)))]


def worst_radius(systems: Sequence[LoopSystems], dt: float) -> float:
    """Largest spectral radius of the sampled loop at ``dt`` over the points."""
    return max(spectral_radius(b.sampled(dt)) for b in systems)


def loop_dt_limit(systems: Sequence[LoopSystems], rtol: float = DT_RTOL
                  ) -> tuple[Limit, np.ndarray, np.ndarray]:
    """The largest dt at which the sampled loop is stable at every point, searched from a
    log scan of :data:`DT_SCAN` values over :data:`DT_RANGE`; with the scan (dt, radius)."""
    grid = np.geomspace(*DT_RANGE, DT_SCAN)
    limit, radii = dt_limit(lambda dt: worst_radius(systems, dt), grid, rtol)
    return limit, grid, radii


def _at_dt(systems: Sequence[LoopSystems], dt: float, keep_poles: bool,
           margins: bool) -> tuple[SampledAtDt, list[Margins] | None]:
    poles = [_sorted_z(np.linalg.eigvals(b.sampled(dt))) for b in systems]
    found = [loop_margins(b, dt) for b in systems] if margins else None
    worst = worst_margins(found, [b.t for b in systems]) if margins else None
    radius = max(float(np.max(np.abs(z))) for z in poles)
    return SampledAtDt(float(dt), radius, tuple(poles) if keep_poles else None, worst), found


def _joint_loop(systems: Sequence[LoopSystems], margins: list[Margins], dt: float,
                joint: int = 0) -> JointLoopResponse:
    """Joint ``joint``'s loop at the point of the smallest disk margin."""
    k = min(range(len(margins)), key=lambda i: margins[i].disk)
    others = tuple(j for j in range(systems[k].n_torques) if j != joint)
    loop = systems[k].open_loop(dt, others)
    omega = margin_frequencies(dt, n=RESPONSE_POINTS)
    response = np.asarray(np.squeeze(loop(frequency_points(omega, dt))), dtype=complex)
    return JointLoopResponse(joint, systems[k].t, float(dt), omega, response, margins[k])


def analyse_sampled(controller: Controller, points: Sequence[LinearisationPoint],
                    dts: Sequence[float], plant_params: PlantParameters | None = None, *,
                    margins: bool = True, nominal: bool = False,
                    fmu: str | Path | None = None, key: str | None = None) -> SampledResult:
    """One loop sampled at each of ``dts`` at every point.

    With ``nominal`` also the dt limit, the radius on :data:`DT_SCAN` and joint 1's loop
    at the point of the smallest disk margin (at ``dts[0]``), and the poles and systems of
    every point are kept.
    """
    params = nominal_parameters() if plant_params is None else plant_params
    with loops_at(controller, points, params, fmu=fmu) as systems:
        at, first = [], None
        for dt in dts:
            found, per_point = _at_dt(systems, dt, nominal, margins)
            at.append(found)
            first = per_point if first is None else first
        extra = {}
        if nominal:
            limit, grid, radii = loop_dt_limit(systems)
            extra = {"dt_limit": limit, "dt_scan": (grid, radii), "systems": systems,
                     "joint_loop": _joint_loop(systems, first, dts[0]) if margins else None}
    return SampledResult(key or controller.name, float(params.FP),
                         tuple(b.t for b in systems), tuple(at), **extra)


def sampled_fp_limit(controller: Controller, points: Sequence[LinearisationPoint],
                     dt: float, fps: Sequence[float], radii: Sequence[float], tol: float,
                     *, fmu: str | Path | None = None) -> Limit:
    """The smallest FP at which the loop sampled at ``dt`` is unstable at some point,
    bisected from a scan (``radii`` at ``fps``) to ``tol`` in FP."""
    def unstable(fp: float) -> bool:
        params = dataclasses.replace(nominal_parameters(), FP=float(fp))
        with loops_at(controller, points, params, fmu=fmu) as systems:
            return not worst_radius(systems, dt) < 1.0

    return first_unstable(fps, [not r < 1.0 for r in radii], unstable, tol)
