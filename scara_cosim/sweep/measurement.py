"""Sensor noise and actuator saturation around a controller, for the runs of a sweep."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from ..control import Controller

__all__ = ["MeasuredController"]


class MeasuredController(Controller):
    """A controller that sees noisy measurements and whose torques saturate.

    The plant and the tracking metrics see the true signals: only the control law reads
    ``y + noise``, and the torque sent to the plant (and logged) is clipped to
    ``[-limit, limit]`` per joint.

    Parameters
    ----------
    inner : Controller
        The control law.
    dt : float
        Communication step; row k of ``noise`` is used at t = k dt.
    noise : array of shape (n, 4), optional
        Offsets of (q1, q2, qd1, qd2) per communication point.
    limits : (float, float), optional
        Torque limits in N.m.
    """

    def __init__(self, inner, dt: float, noise: Sequence[Sequence[float]] | None = None,
                 limits: tuple[float, float] | None = None) -> None:
        self.inner = inner
        self.name, self.n_states = inner.name, inner.n_states
        self._inv_dt = 1.0 / dt
        self._noise = None if noise is None else np.asarray(noise, dtype=float)
        # the Python loop indexes rows of plain floats (numpy scalars are slower there)
        self._noise_rows = None
        self._lim1, self._lim2 = limits if limits is not None else (float("inf"),) * 2

    def initial_state(self):
        return self.inner.initial_state()

    def compiled_law(self):
        """The inner law, with this noise and these limits applied by the compiled loop."""
        inner = self.inner.compiled_law()
        if inner is None:
            return None
        return dataclasses.replace(inner, noise=self._noise, noise_rate=self._inv_dt,
                                   limits=(self._lim1, self._lim2))

    def fmu_law(self):
        """The inner controller FMU, with this noise and these limits applied by the master."""
        inner = self.inner.fmu_law()
        if inner is None:
            return None
        return dataclasses.replace(inner, noise=self._noise, noise_rate=self._inv_dt,
                                   limits=(self._lim1, self._lim2))

    def gains(self):
        return self.inner.gains()

    def _measured(self, t: float, y: Sequence[float]) -> Sequence[float]:
        if self._noise is None:
            return y
        if self._noise_rows is None:
            self._noise_rows = self._noise.tolist()
        n = self._noise_rows[int(t * self._inv_dt + 0.5)]
        return (y[0] + n[0], y[1] + n[1], y[2] + n[2], y[3] + n[3])

    def torque(self, t, xc, y, r):
        tau1, tau2 = self.inner.torque(t, xc, self._measured(t, y), r)
        lim1, lim2 = self._lim1, self._lim2
        # comparisons keep a NaN torque NaN, so the master still reports it
        tau1 = lim1 if tau1 > lim1 else (-lim1 if tau1 < -lim1 else tau1)
        tau2 = lim2 if tau2 > lim2 else (-lim2 if tau2 < -lim2 else tau2)
        return tau1, tau2

    def state_derivative(self, t, xc, y, r):
        return self.inner.state_derivative(t, xc, self._measured(t, y), r)
