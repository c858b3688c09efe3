"""Frozen-time poles against the plant's inertia factor FP, and the linear stability limit in FP.

The plant is the FMU with FP set (acting from t = 0); every controller keeps its nominal
model. For each FP the loop is linearised at every point of the flower
(:mod:`scara_cosim.analysis.linear.linearisation`); the *linear stability limit* is the smallest FP at which
some pole reaches Re >= 0 at some point, located by a coarse scan and bisection on
[1, ceiling], where the ceiling is the smallest FP at which M(q) stops being positive
definite for some q2 (:func:`scara_cosim.model.dynamics.fp_ceiling`, docs/model.md).
Beyond it the plant is not physical, so a loop stable up to the ceiling is reported as
such, not given a number above it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from scara_cosim.fmi import resolve_fmu
from scara_cosim.model import fp_ceiling, nominal_parameters
from scara_cosim.study.paper import PAPER_FP_TOLERATED

from scara_cosim.analysis.linear.linearisation import (ControllerPoles, LinearisationPoint, controller_poles,
                            linearisation_points)
from scara_cosim.analysis.sampled.discrete import first_unstable

__all__ = [
    "FpSweep",
    "StabilityLimit",
    "FpRow",
    "sweep_fp",
    "linear_stability_limit",
    "time_domain_limits",
    "fp_table",
]


@dataclasses.dataclass(frozen=True)
class FpSweep:
    """Poles of one loop on a grid of FP.

    Attributes
    ----------
    controller : str
    fps : tuple of float
    poles : tuple of ControllerPoles
        One entry per FP, every linearisation point.
    """

    controller: str
    fps: tuple[float, ...]
    poles: tuple[ControllerPoles, ...]

    @property
    def max_real(self) -> np.ndarray:
        """Largest real part over the trajectory, per FP."""
        return np.array([cp.max_real for cp in self.poles])


@dataclasses.dataclass(frozen=True)
class StabilityLimit:
    """Smallest FP at which the linearised loop has a pole with Re >= 0 somewhere.

    Attributes
    ----------
    controller : str
    fp_limit : float or None
        Smallest FP found unstable; the boundary lies in ``(fp_stable, fp_limit]`` with
        ``fp_limit - fp_stable <= tol``. None when the loop is stable on the whole
        range up to the ceiling.
    fp_stable : float or None
        Largest FP found stable below ``fp_limit`` (None if FP = 1 is unstable already).
    tol : float
        Bracket width of the bisection, in FP.
    ceiling : float
        Upper end of the search: where M stops being positive definite (docs/model.md).
    max_real_at_ceiling : float or None
        Largest real part at the top of the range, when it was stable there.
    n_points : int
        Linearisation points per FP.
    monotone : bool
        False when the coarse scan found a stable FP above an unstable one.
    """

    controller: str
    fp_limit: float | None
    fp_stable: float | None
    tol: float
    ceiling: float
    max_real_at_ceiling: float | None
    n_points: int
    monotone: bool

    @property
    def stable_to_ceiling(self) -> bool:
        """True when no pole reaches Re >= 0 below the ceiling."""
        return self.fp_limit is None


@dataclasses.dataclass(frozen=True)
class FpRow:
    """One row of the FP table: the linear limit beside the time-domain and paper values."""

    controller: str
    linear_limit: float | None
    linear_stable_to_ceiling: bool
    linear_tol: float
    time_domain: float | None
    paper: float | None
    ceiling: float
    time_domain_searched: bool = False


def _key(controller, key: str | None) -> str:
    if key is not None:
        return key
    return controller if isinstance(controller, str) else controller.name


def _grid_poles(controller, fps: Sequence[float], points, fmu) -> tuple[ControllerPoles, ...]:
    nominal = nominal_parameters()
    return tuple(controller_poles(controller, points, dataclasses.replace(nominal, FP=float(fp)),
                                  fmu=fmu) for fp in fps)


def sweep_fp(controller, fps: Sequence[float] | None = None,
             points: Sequence[LinearisationPoint] | None = None, *,
             fmu: str | Path | None = None, key: str | None = None) -> FpSweep:
    """Poles of ``controller``'s loop with the plant's FP on a grid.

    Parameters
    ----------
    controller : str or Controller
        Registry name (paper gains, nominal model) or a controller object.
    fps : sequence of float, optional
        FP grid; 12 values from 1 to just below the ceiling when omitted.
    points : sequence of LinearisationPoint, optional
        Default :func:`linearisation_points`.
    fmu : str or Path, optional
        The FMU file.
    key : str, optional
        Name of the result; the registry name (or the controller's name) when omitted.
    """
    pts = linearisation_points() if points is None else tuple(points)
    fmu = resolve_fmu(fmu)
    if fps is None:
        fps = np.linspace(1.0, fp_ceiling() - 0.01, 12)
    fps = tuple(float(f) for f in fps)
    return FpSweep(_key(controller, key), fps, _grid_poles(controller, fps, pts, fmu))


def linear_stability_limit(controller,
                           points: Sequence[LinearisationPoint] | None = None, *,
                           tol: float = 0.1, sweep: FpSweep | None = None,
                           fmu: str | Path | None = None,
                           key: str | None = None) -> StabilityLimit:
    """Smallest FP in [1, ceiling) at which some frozen-time pole has Re >= 0.

    A coarse scan (``sweep``, or :func:`sweep_fp`'s default grid) brackets the first
    unstable FP; bisection then narrows the bracket to ``tol``. Instability is assumed
    not to come and go inside one coarse interval (``monotone`` reports whether the scan
    itself saw it come and go).

    Parameters
    ----------
    controller : str or Controller
        Registry name or a controller object.
    points : sequence of LinearisationPoint, optional
        Default :func:`linearisation_points`.
    tol : float
        Final bracket width in FP (> 0).
    sweep : FpSweep, optional
        A scan already computed for this controller and these points.
    fmu : str or Path, optional
        The FMU file.
    """
    if not tol > 0.0:
        raise ValueError(f"tol={tol!r} must be > 0")
    pts = linearisation_points() if points is None else tuple(points)
    fmu = resolve_fmu(fmu)
    ceiling = fp_ceiling()
    name = _key(controller, key)
    scan = sweep_fp(controller, points=pts, fmu=fmu, key=name) if sweep is None else sweep
    found = first_unstable(
        scan.fps, scan.max_real >= 0.0,
        lambda fp: _grid_poles(controller, (fp,), pts, fmu)[0].max_real >= 0.0, tol)
    top = float(scan.max_real[-1]) if found.limit is None else None
    return StabilityLimit(name, found.limit, found.stable, tol, ceiling, top, len(pts),
                          found.monotone)


def time_domain_limits(results: Mapping | None = None) -> dict[str, float | None] | None:
    """Largest tolerated FP per controller from the co-simulation search, if at hand.

    Parameters
    ----------
    results : mapping, optional
        Controller name to a :class:`scara_cosim.study.robustness.FpSearchResult` or its
        ``to_dict()`` form (as in ``robustness.json``). The search takes minutes, so it
        is never started from here; without results this returns None.

    Returns
    -------
    dict or None
        Name to the largest tolerated FP; a name whose search tolerated no FP maps to
        None, a name that was not searched is absent, and so is one whose search did not
        end (status "error": it tolerated nothing, it found nothing).
    """
    if not results:
        return None
    out: dict[str, float | None] = {}
    for name, res in results.items():
        if isinstance(res, Mapping):
            status, value = res.get("status", "ok"), res.get("fp_tolerated")
        else:
            status, value = getattr(res, "status", "ok"), getattr(res, "fp_tolerated", None)
        if status != "ok":
            continue
        out[name] = None if value is None else float(value)
    return out


def fp_table(limits: Mapping[str, StabilityLimit],
             time_domain: Mapping[str, float | None] | None = None,
             paper: Mapping[str, float | None] | None = None) -> tuple[FpRow, ...]:
    """Rows joining the linear limits, the time-domain limits (or None) and the paper's.

    ``paper`` maps names to the paper's value (None for a variant); by default the
    paper's value of a registry name.
    """
    paper = PAPER_FP_TOLERATED if paper is None else paper
    time_domain = time_domain or {}
    rows = []
    for name, lim in limits.items():
        rows.append(FpRow(controller=name, linear_limit=lim.fp_limit,
                          linear_stable_to_ceiling=lim.stable_to_ceiling, linear_tol=lim.tol,
                          time_domain=time_domain.get(name), paper=paper.get(name),
                          ceiling=lim.ceiling, time_domain_searched=name in time_domain))
    return tuple(rows)
