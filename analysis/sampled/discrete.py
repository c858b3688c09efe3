"""The sampled-data loop at one frozen point: ZOH plant, the master's discrete law, poles, dt limit, margins.

The master (docs/experiments.md) reads ``x_k``, computes ``tau_k = K(x_k, z_k)``, holds it
over ``[t_k, t_k + dt]`` while the FMU integrates, and steps the controller's own states by
forward Euler, ``z_{k+1} = z_k + dt f(x_k, z_k)``. Linearised at a point, with the plant
``x' = A x + B tau`` and the law ``tau = Kx x + Kz z``, ``z' = Fx x + Fz z``, that loop is

    x_{k+1} = Phi x_k + Gamma tau_k          (Phi, Gamma: the ZOH discretisation at dt)
    z_{k+1} = z_k + dt (Fx x_k + Fz z_k)

and as dt goes to 0 its matrix is ``I + dt A_cl + O(dt^2)``, so ``log(z) / dt`` tends to the
continuous loop's poles. The matrices here carry no FMU: :mod:`scara_cosim.analysis.sampled.loops`
fills them from the plant FMU and the controller objects.

Margins break the loop at the plant input (the torques): the loop transfer is
``L = -K P`` (2 x 2), closed by negative unit feedback, so that python-control's
``stability_margins`` and ``disk_margins`` read it with their own convention.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from scara_cosim.analysis.numbers import finite_or_none

__all__ = ["LoopSystems", "zoh", "spectral_radius", "Limit", "first_unstable", "dt_limit", "Margins",
           "frequency_points", "loop_margins", "margin_frequencies"]


@dataclasses.dataclass(frozen=True)
class LoopSystems:
    """The linearised plant and law at one point.

    Attributes
    ----------
    t : float
        Time of the point on the reference, s.
    a, b : ndarray
        Plant ``x' = a x + b tau``; x has ``n`` entries, tau ``m``.
    kx, kz : ndarray
        Law's torque ``tau = kx x + kz z``, shapes (m, n) and (m, nz).
    fx, fz : ndarray
        Law's states ``z' = fx x + fz z``, shapes (nz, n) and (nz, nz).
    stepped : callable or None
        A law the master steps as it is, not by forward Euler (a controller FMU's):
        ``stepped(dt)`` is its ``(F, G, H, D)`` at dt, ``z_{k+1} = F z_k + G x_k``,
        ``tau_k = H z_k + D x_k`` (:mod:`scara_cosim.analysis.linear.fmu_law`); the
        continuous loop still reads ``kx, kz, fx, fz``. None for a law in Python.
    """

    t: float
    a: np.ndarray
    b: np.ndarray
    kx: np.ndarray
    kz: np.ndarray
    fx: np.ndarray
    fz: np.ndarray
    stepped: Callable | None = dataclasses.field(default=None, compare=False, repr=False)

    @classmethod
    def static(cls, a, b, kx, t: float = 0.0) -> LoopSystems:
        """A law without states, ``tau = kx x``."""
        a, b, kx = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (a, b, kx))
        return cls(t, a, b, kx, np.zeros((kx.shape[0], 0)), np.zeros((0, a.shape[0])),
                   np.zeros((0, 0)))

    @property
    def n_torques(self) -> int:
        return self.b.shape[1]

    def _augmented(self, dt: float | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The open loop on states ``[x, z]``: (A, B, gain), the plant's torque entering
        through B and the law's torque being ``gain @ [x, z]``; continuous for
        ``dt=None``, else the ZOH plant and the master's forward-Euler law."""
        plant_a, plant_b = (self.a, self.b) if dt is None else zoh(self.a, self.b, dt)
        gain = (self.kx, self.kz)
        if dt is not None and self.stepped is not None:
            law_a, law_b, kz, kx = self.stepped(dt)
            gain = (kx, kz)
        else:
            n_z = self.fz.shape[0]
            law_a = self.fz if dt is None else np.eye(n_z) + dt * self.fz
            law_b = self.fx if dt is None else dt * self.fx
        n_z = law_a.shape[0]
        a = np.block([[plant_a, np.zeros((plant_a.shape[0], n_z))], [law_b, law_a]])
        b = np.vstack((plant_b, np.zeros((n_z, self.n_torques))))
        return a, b, np.hstack(gain)

    def _closed(self, dt: float | None) -> np.ndarray:
        a, b, gain = self._augmented(dt)
        return a + b @ gain

    def continuous(self) -> np.ndarray:
        """The continuous loop's matrix, states ``[x, z]``."""
        return self._closed(None)

    def sampled(self, dt: float) -> np.ndarray:
        """The sampled loop's matrix at ``dt``, states ``[x_k, z_k]``."""
        return self._closed(dt)

    def open_loop(self, dt: float | None, closed: tuple[int, ...] = ()):
        """``L`` at the plant input as a ``control.ss`` (continuous for ``dt=None``).

        Inputs are the torques not in ``closed``; the torques in ``closed`` are fed back
        as in the loop (loop at a time: break one, keep the others closed). Output i is
        minus the law's torque of input i.
        """
        import control

        a, b, gain = self._augmented(dt)
        shut = list(closed)
        free = [i for i in range(self.n_torques) if i not in shut]
        return control.ss(a + b[:, shut] @ gain[shut], b[:, free], -gain[free],
                          np.zeros((len(free), len(free))), 0 if dt is None else dt)


def zoh(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Phi, Gamma)`` of ``x' = a x + b u`` with u held over dt.

    The exponential of ``[[a, b], [0, 0]] dt`` holds both, as in ``control.sample_system``
    (method "zoh", through scipy's ``cont2discrete``); built here directly, because the
    dt limit's search evaluates it thousands of times and python-control's system objects
    cost twenty times the exponential (tests/test_sampled_data.py compares the two).

    See Also
    --------
    spectral_radius : whether the sampled loop is stable (below 1).

    Examples
    --------
    >>> import numpy as np
    >>> from scara_cosim.analysis.sampled import zoh
    >>> ad, bd = zoh(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), 0.1)
    >>> ad
    array([[1. , 0.1],
           [0. , 1. ]])
    >>> bd.round(3)
    array([[0.005],
           [0.1  ]])
    """
    from scipy.linalg import expm

    n, m = b.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = a, b
    both = expm(block * dt)
    return both[:n, :n], both[:n, n:]


def spectral_radius(matrix: np.ndarray) -> float:
    """Largest |eigenvalue|: < 1 means the sampled loop is asymptotically stable."""
    return float(np.max(np.abs(np.linalg.eigvals(matrix))))


@dataclasses.dataclass(frozen=True)
class Limit:
    """Where a loop first loses stability along one quantity (dt, FP), bracketed.

    Attributes
    ----------
    limit : float or None
        Smallest value found unstable; the boundary lies in ``(stable, limit]``. None
        when the whole range is stable.
    stable : float or None
        Largest value found stable below it (the range's top when ``limit`` is None);
        None when the range's bottom is unstable.
    tol : float
        Width of the final bracket: absolute, or relative to ``limit`` if ``relative``.
    relative : bool
    monotone : bool
        False when the scan found a stable value above an unstable one (the search then
        reports the first boundary).
    """

    limit: float | None
    stable: float | None
    tol: float
    relative: bool
    monotone: bool

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def first_unstable(grid, unstable, is_unstable: Callable[[float], bool], tol: float,
                   relative: bool = False) -> Limit:
    """Bisect between the last stable and the first unstable value of a scan.

    Parameters
    ----------
    grid : sequence of float
        The scanned values, increasing.
    unstable : sequence of bool
        The scan's verdicts, one per value.
    is_unstable : callable
        The verdict at any value (called inside the bracket only).
    tol : float
        Final bracket width (> 0), relative to the upper end if ``relative``.
    """
    if not tol > 0.0:
        raise ValueError(f"tol={tol!r} must be > 0")
    grid, unstable = [float(g) for g in grid], [bool(u) for u in unstable]
    if not any(unstable):
        return Limit(None, grid[-1], tol, relative, True)
    first = unstable.index(True)
    monotone = all(unstable[first:])
    if first == 0:
        return Limit(grid[0], None, tol, relative, monotone)
    lo, hi = grid[first - 1], grid[first]
    while hi - lo > (tol * hi if relative else tol):
        mid = 0.5 * (lo + hi)
        if is_unstable(mid):
            hi = mid
        else:
            lo = mid
    return Limit(hi, lo, tol, relative, monotone)


def dt_limit(radius: Callable[[float], float], grid: np.ndarray, rtol: float = 1e-3
             ) -> tuple[Limit, np.ndarray]:
    """The largest stable sample time: a scan of ``radius(dt) >= 1`` on ``grid``, then
    bisection to ``rtol`` relative to the limit; with the scan's radii.

    ``radius(dt)`` is the spectral radius of the sampled loop (the worst over the points).
    """
    grid = np.asarray(grid, dtype=float)
    if grid.size < 2 or not (grid[0] > 0.0 and np.all(np.diff(grid) > 0.0)
                             and math.isfinite(grid[-1])):
        raise ValueError(f"the dt grid {grid.tolist()} must be positive, finite and increasing")
    radii = np.array([radius(float(dt)) for dt in grid])
    limit = first_unstable(grid, ~(radii < 1.0), lambda dt: not radius(dt) < 1.0, rtol,
                           relative=True)
    return limit, radii


@dataclasses.dataclass(frozen=True)
class Margins:
    """Margins of one loop broken at the plant input.

    Attributes
    ----------
    gain : tuple of float
        Per torque, loop at a time (the other torque's loop closed): the upper gain margin,
        the smallest factor above 1 on that torque at which the loop loses stability (inf
        when none).
    gain_lower : tuple of float
        Per torque: the largest such factor below 1 (0 when none).
    phase : tuple of float
        Per torque: the phase margin in degrees, the smallest over the crossings of
        |L| = 1 (inf when there is none).
    disk : float
        The MIMO (multi-loop) disk margin alpha, skew 0: every torque channel may take an
        independent gain and phase change inside the disk of that size at once.
    disk_gain_db, disk_phase_deg : float
        The gain (dB) and phase (deg) change that disk guarantees.
    """

    gain: tuple[float, ...]
    gain_lower: tuple[float, ...]
    phase: tuple[float, ...]
    disk: float
    disk_gain_db: float
    disk_phase_deg: float

    def to_dict(self) -> dict:
        return {k: finite_or_none(v) for k, v in dataclasses.asdict(self).items()}


#: Points of the disk margin's log grid (the closed-loop poles' frequencies join it).
DISK_GRID = 40


def margin_frequencies(dt: float | None, low: float = 1e-2, high: float = 1e4,
                       n: int = 300) -> np.ndarray:
    """The margins' frequency grid: log-spaced, up to just below the Nyquist frequency
    for a sampled loop."""
    top = high if dt is None else math.pi / dt * (1.0 - 1e-9)
    return np.geomspace(low, top, n)


def frequency_points(omega, dt: float | None):
    """Where a loop's frequency response is evaluated: ``s = j omega`` for a continuous
    loop, ``z = exp(j omega dt)`` for one sampled at dt (scalars or arrays)."""
    return 1j * omega if dt is None else np.exp(1j * np.asarray(omega) * dt)


def loop_margins(systems: LoopSystems, dt: float | None) -> Margins:
    """Gain and phase margins per torque and the multi-loop disk margin at ``dt``.

    ``dt=None`` analyses the continuous loop.
    """
    upper, lower, phases = [], [], []
    for i in range(systems.n_torques):
        others = tuple(j for j in range(systems.n_torques) if j != i)
        up, low, pm = _siso_margins(systems.open_loop(dt, others), dt)
        upper.append(up)
        lower.append(low)
        phases.append(pm)
    disk = _refined_disk_margin(systems, dt)
    return Margins(tuple(upper), tuple(lower), tuple(phases), *disk)


def _siso_margins(loop, dt: float | None) -> tuple[float, float, float]:
    """(upper gain margin, lower gain margin, phase margin) of a SISO loop.

    The crossings (Im L = 0 with Re L < 0; |L| = 1) are bracketed on
    :func:`margin_frequencies` and located with scipy's ``brentq`` on L itself. A sampled
    loop's response is also real at the Nyquist frequency (z = -1), where a grid can only
    approach it, so that point is evaluated as well. (``control.stability_margins`` finds
    the crossings of a sampled loop from polynomial roots on the unit circle: with poles
    clustered at z = 1 it reports spurious crossings and misses z = -1.)
    """
    def response(w: float) -> complex:
        return complex(np.squeeze(loop(frequency_points(w, dt))))

    omega = margin_frequencies(dt)
    values = np.squeeze(loop(frequency_points(omega, dt)))
    found = []
    for w in _crossings(omega, values.imag, lambda w: response(w).imag):
        value = response(w)
        if value.real < 0.0:
            found.append(-1.0 / value.real)
    if dt is not None:
        at_nyquist = complex(np.squeeze(loop(-1.0)))
        if at_nyquist.real < 0.0:
            found.append(-1.0 / at_nyquist.real)
    phases = [180.0 + math.degrees(np.angle(response(w)))
              for w in _crossings(omega, np.abs(values) - 1.0, lambda w: abs(response(w)) - 1.0)]
    phases = [p - 360.0 if p > 180.0 else p for p in phases]
    return (min((g for g in found if g > 1.0), default=math.inf),
            max((g for g in found if g < 1.0), default=0.0),
            min(phases, default=math.inf))


def _crossings(omega: np.ndarray, values: np.ndarray, function) -> list[float]:
    """The zeros of ``function`` between grid points where ``values`` changes sign."""
    from scipy.optimize import brentq

    change = np.nonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0)[0]
    return [brentq(function, omega[k], omega[k + 1], xtol=1e-14, rtol=1e-13) for k in change]


def _pole_frequencies(closed_loop: np.ndarray, dt: float | None) -> np.ndarray:
    """Where the closed loop's poles resonate: a lightly damped pole makes a peak of S
    narrower than any log grid's spacing, so its frequencies join the grid."""
    poles = np.linalg.eigvals(closed_loop).astype(complex)
    if dt is not None:
        poles = np.log(poles[poles != 0]) / dt
    return np.concatenate((np.abs(poles.imag), np.abs(poles)))


def _refined_disk_margin(systems: LoopSystems, dt: float | None) -> tuple[float, float, float]:
    """``control.disk_margins`` at the worst frequency: found on a log grid joined by the
    closed-loop poles' frequencies, then by a bounded scalar search between the worst
    grid point's neighbours.

    The search evaluates what ``disk_margins`` evaluates, slycot's ``ab13md`` bound on
    mu(S - I/2), at one frequency at a time, to about 1e-7 of the frequency.
    """
    import control
    from scipy.optimize import minimize_scalar
    from slycot import ab13md

    loop = systems.open_loop(dt)
    grid = margin_frequencies(dt, n=DISK_GRID)
    extra = _pole_frequencies(systems.continuous() if dt is None else systems.sampled(dt), dt)
    omega = np.unique(np.concatenate((grid, extra[(extra > grid[0]) & (extra < grid[-1])])))
    alpha = np.asarray(control.disk_margins(loop, omega, returnall=True)[0])
    k = int(np.argmin(alpha))
    n = systems.n_torques
    balanced = control.ss([], [], [], np.eye(n)).feedback(loop) - 0.5 * np.eye(n)
    ones = np.ones(n, dtype=int)

    def inverse_alpha(w: float) -> float:
        value = np.asarray(balanced(frequency_points(w, dt)), dtype=complex).reshape(n, n)
        return float(ab13md(value, ones, 2 * ones)[0])

    lo, hi = omega[max(k - 1, 0)], omega[min(k + 1, len(omega) - 1)]
    best = minimize_scalar(lambda x: -inverse_alpha(math.exp(x)),
                           bounds=(math.log(lo), math.log(hi)), method="bounded",
                           options={"xatol": 1e-7})
    w = math.exp(best.x) if -best.fun > 1.0 / alpha[k] else float(omega[k])
    dm, dgm, dpm = control.disk_margins(loop, np.array([w]))
    return float(dm), float(dgm), float(dpm)
