"""Tracking-error and control-effort indexes of a run (docs/experiments.md), from sampled signals.

Error integrals use the trapezoidal rule on the samples at the communication points, which is
all a co-simulation master sees of the signals (docs/experiments.md) and is exact for signals
that are linear between samples. For a smooth integrand g on a uniform step h its error
is ``h^2/12 (g'(t_end) - g'(t_0)) + O(h^4)``; for the 1 ms step and the flower's slow
errors it is far below the other differences with the paper. The torque effort is the
exact integral of the held (zero-order-hold) torque. The grid may be non-uniform.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = ["TrackingMetrics", "tracking_metrics", "trapezoid"]


def trapezoid(g: np.ndarray, t: np.ndarray) -> float:
    """Trapezoidal integral of samples g over the (possibly non-uniform) grid t.

    Summed by numpy's pairwise sum, not a BLAS dot: a multi-threaded BLAS splits a long
    dot by thread, so its last bits would depend on the machine's thread count.
    """
    g = np.asarray(g, dtype=float)
    dt = np.diff(t)
    return float(np.sum(dt * (0.5 * (g[1:] + g[:-1]))))


@dataclasses.dataclass(frozen=True)
class TrackingMetrics:
    """Indexes of one run; ``_x``/``_y`` per Cartesian axis, ``_1``/``_2`` per joint torque.

    Attributes
    ----------
    duration : float
        ``t[-1] - t[0]`` in s.
    ise_x, ise_y : float
        Integral of e^2 dt (m^2 s).
    itse_x, itse_y : float
        Integral of t e^2 dt (m^2 s^2), t being absolute time.
    iae_x, iae_y : float
        Integral of |e| dt (m s).
    itae_x, itae_y : float
        Integral of t |e| dt (m s^2).
    peak_x, peak_y : float
        Largest sampled |e| (m).
    peak_norm : float
        Largest sampled sqrt(ex^2 + ey^2) (m).
    rms_x, rms_y : float
        ``sqrt(ISE / duration)`` (m), the time-RMS consistent with the ISE.
    effort_1, effort_2 : float or None
        Integral of tau_i^2 dt (N^2 m^2 s); None when no torques were given. The torque
        is held over each step, so this is the exact left sum, not a trapezoid.
    tv_1, tv_2 : float or None
        Total variation ``sum |tau_i[k+1] - tau_i[k]|`` (N.m), a chattering index.
    """

    duration: float
    ise_x: float
    ise_y: float
    itse_x: float
    itse_y: float
    iae_x: float
    iae_y: float
    itae_x: float
    itae_y: float
    peak_x: float
    peak_y: float
    peak_norm: float
    rms_x: float
    rms_y: float
    effort_1: float | None = None
    effort_2: float | None = None
    tv_1: float | None = None
    tv_2: float | None = None

    def to_dict(self) -> dict:
        """Nested plain-float mapping, e.g. ``{"ise": {"x": .., "y": ..}, ...}``.

        Torque indexes are under ``"effort"`` and ``"torque_tv"`` with keys ``"tau1"``,
        ``"tau2"`` (values None when no torques were given).
        """
        out: dict = {"duration": self.duration, "peak_norm": self.peak_norm}
        for key in ("ise", "itse", "iae", "itae", "peak", "rms"):
            out[key] = {"x": getattr(self, f"{key}_x"), "y": getattr(self, f"{key}_y")}
        out["effort"] = {"tau1": self.effort_1, "tau2": self.effort_2}
        out["torque_tv"] = {"tau1": self.tv_1, "tau2": self.tv_2}
        return out


def tracking_metrics(
    t: np.ndarray,
    ex: np.ndarray,
    ey: np.ndarray,
    tau: np.ndarray | None = None,
) -> TrackingMetrics:
    """Compute the indexes from samples at the communication points.

    Parameters
    ----------
    t : array_like, shape (N,)
        Strictly increasing sample times in s, N >= 2.
    ex, ey : array_like, shape (N,)
        Cartesian tracking errors ``xd - x`` and ``yd - y`` in m.
    tau : array_like, shape (N, 2), optional
        Joint torques in N.m, each held from its sample to the next (zero-order hold).

    Returns
    -------
    TrackingMetrics

    Raises
    ------
    ValueError
        On mismatched shapes, fewer than two samples, a non-increasing time grid or
        non-finite values.

    See Also
    --------
    simulate : its result carries these metrics of its run.

    Examples
    --------
    >>> import numpy as np
    >>> from scara_cosim.sim import tracking_metrics
    >>> t = np.linspace(0.0, 1.0, 101)
    >>> m = tracking_metrics(t, np.full_like(t, 0.1), np.zeros_like(t))
    >>> round(m.ise_x, 6), round(m.iae_x, 6), m.ise_y
    (0.01, 0.1, 0.0)
    """
    t, ex, ey = _checked_samples(t, ex, ey)
    duration = float(t[-1] - t[0])
    ax, ay = _axis_indexes(t, ex, duration), _axis_indexes(t, ey, duration)
    fields = {f"{k}_x": v for k, v in ax.items()} | {f"{k}_y": v for k, v in ay.items()}
    fields["peak_norm"] = float(np.hypot(ex, ey).max())
    if tau is not None:
        fields.update(_torque_indexes(t, tau))
    return TrackingMetrics(duration=duration, **fields)


def _checked_samples(t, ex, ey) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=float)
    ex = np.asarray(ex, dtype=float)
    ey = np.asarray(ey, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"t must be one-dimensional with at least 2 samples, got shape {t.shape}")
    if ex.shape != t.shape or ey.shape != t.shape:
        raise ValueError(f"ex {ex.shape} and ey {ey.shape} must have the shape of t {t.shape}")
    if not np.all(np.diff(t) > 0.0):
        raise ValueError("t must be strictly increasing")
    for name, arr in (("t", t), ("ex", ex), ("ey", ey)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} contains non-finite values")
    return t, ex, ey


def _axis_indexes(t: np.ndarray, e: np.ndarray, duration: float) -> dict[str, float]:
    e2, ea = e * e, np.abs(e)
    ise = trapezoid(e2, t)
    return {
        "ise": ise,
        "itse": trapezoid(t * e2, t),
        "iae": trapezoid(ea, t),
        "itae": trapezoid(t * ea, t),
        "peak": float(ea.max()),
        "rms": math.sqrt(ise / duration),
    }


def _torque_indexes(t: np.ndarray, tau) -> dict[str, float]:
    tau = np.asarray(tau, dtype=float)
    if tau.shape != (t.size, 2):
        raise ValueError(f"tau must have shape ({t.size}, 2), got {tau.shape}")
    if not np.all(np.isfinite(tau)):
        raise ValueError("tau contains non-finite values")
    tv = np.abs(np.diff(tau, axis=0)).sum(axis=0)
    # Zero-order hold: tau[k] acts on [t[k], t[k+1]), the last sample acts on nothing.
    effort = np.sum(np.diff(t)[:, None] * tau[:-1] ** 2, axis=0)  # no BLAS: see trapezoid
    return {"effort_1": float(effort[0]), "effort_2": float(effort[1]),
            "tv_1": float(tv[0]), "tv_2": float(tv[1])}
