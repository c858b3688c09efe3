"""The SR-800 plant's equations for the reference: its dynamics in each friction mode, the mode decision and its events.

:func:`coefficients` gives the plant's coefficients as plain floats and :class:`Plant` the
dynamics of one parameter set (docs/model.md); :mod:`references.reference_plant`
integrates them.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

from scara_cosim.model.parameters import nominal_parameters

__all__ = ["Plant", "coefficients"]

# Slack for "sigma * qdd >= 0" of a joint leaving rest: at a breakaway root qdd is only
# zero to rounding, and the P-matrix property makes the choice unique outside that band.
_SLIDE_TOL = 1e-10


def coefficients(params=None) -> dict[str, float]:
    """Return the plant coefficients as a plain dict.

    Parameters
    ----------
    params : PlantParameters, mapping or None
        None gives the nominal values; a mapping overrides only the names it holds, so a
        test can write ``{"fc1": 0.0}``.

    Returns
    -------
    dict of str to float
    """
    base = dataclasses.asdict(nominal_parameters())
    if params is None:
        return base
    if dataclasses.is_dataclass(params):
        return {k: float(v) for k, v in dataclasses.asdict(params).items()}
    if isinstance(params, Mapping):
        unknown = set(params) - set(base)
        if unknown:
            raise KeyError(f"unknown plant coefficients {sorted(unknown)}")
        base.update({k: float(v) for k, v in params.items()})
        return base
    raise TypeError(f"params must be PlantParameters, a mapping or None, not {type(params)!r}")


class Plant:
    """Dynamics of one parameter set, in plain floats because 2x2 numpy is slower."""

    def __init__(self, c: Mapping[str, float]):
        self.c = dict(c)
        self.fc = (self.c["fc1"], self.c["fc2"])
        self._events: dict[tuple[int, int], tuple[list, list]] = {}

    def mass(self, q2: float, fp: float) -> tuple[float, float, float]:
        """Return (M11, M12, M22); FP scales M12 and M22 only (paper eq. 22)."""
        c, c2 = self.c, math.cos(q2)
        m11 = c["M11_0"] + c["M11_c2"] * c2
        m12 = c["M12_0"] * fp + c["M12_c2"] * c2
        m22 = c["M22_0"] * fp
        if m11 <= 0.0 or m11 * m22 - m12 * m12 <= 0.0:
            raise FloatingPointError(f"M(q) not positive definite at q2={q2!r}, FP={fp!r}")
        return m11, m12, m22

    def bias(self, q2: float, qd1: float, qd2: float, tau1: float, tau2: float) -> tuple[float, float]:
        """Return tau - C(q, qd) qd."""
        c, s2 = self.c, math.sin(q2)
        cq1 = (c["C11_0"] - c["C11_s2"] * s2 * qd2) * qd1 - c["C12_s2"] * s2 * (qd1 + qd2) * qd2
        cq2 = c["C21_s2"] * s2 * qd1 * qd1 + c["C22_0"] * qd2
        return tau1 - cq1, tau2 - cq2

    def accel(self, q2, qd1, qd2, tau1, tau2, fp, m1, m2):
        """Return (qdd1, qdd2, f1, f2) in mode (m1, m2).

        A stuck joint (m = 0) has qdd = 0 and f is the friction torque needed to hold it;
        a sliding joint has f = fc * m.
        """
        m11, m12, m22 = self.mass(q2, fp)
        b1, b2 = self.bias(q2, qd1, qd2, tau1, tau2)
        fc1, fc2 = self.fc
        if m1 and m2:
            f1, f2 = fc1 * m1, fc2 * m2
            r1, r2 = b1 - f1, b2 - f2
            det = m11 * m22 - m12 * m12
            return (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det, f1, f2
        if m2:
            f2 = fc2 * m2
            a2 = (b2 - f2) / m22
            return 0.0, a2, b1 - m12 * a2, f2
        if m1:
            f1 = fc1 * m1
            a1 = (b1 - f1) / m11
            return a1, 0.0, f1, b2 - m12 * a1
        return 0.0, 0.0, b1, b2

    def rhs(self, t, y, tau1, tau2, fp, m1, m2, *_):
        """Right-hand side for solve_ivp in a fixed mode (``_``: event-only arguments)."""
        _, q2, qd1, qd2 = y.tolist()
        a1, a2, _, _ = self.accel(q2, qd1, qd2, tau1, tau2, fp, m1, m2)
        return [qd1, qd2, a1, a2]

    def events(self, mode: tuple[int, int]) -> tuple[list, list]:
        """Return the terminal event functions of ``mode`` and what each one means.

        Built once per mode, since solve_ivp passes the segment's torques in ``args``.
        """
        if mode in self._events:
            return self._events[mode]
        funcs, meaning = [], []
        for i in (0, 1):
            if mode[i]:
                funcs.append(self._stop_event(i, mode[i]))
                meaning.append((i, 0))
            else:
                for sigma in (1, -1):
                    funcs.append(self._break_event(i, sigma))
                    meaning.append((i, sigma))
        self._events[mode] = (funcs, meaning)
        return funcs, meaning

    def _stop_event(self, i: int, sigma: int):
        # A joint that leaves rest at t0 has qd_i(t0) = 0, a root the root finder would
        # return again and again (a micro-slip that stops within the first step would then
        # stall). qd_i / (t - t0), with its limit qdd_i at t0, has the same later roots.
        def event(t, y, tau1, tau2, fp, m1, m2, t0, rest1, rest2):
            if not (rest1, rest2)[i]:
                return y[2 + i]
            if t > t0:
                return y[2 + i] / (t - t0)
            _, q2, qd1, qd2 = y.tolist()
            return self.accel(q2, qd1, qd2, tau1, tau2, fp, m1, m2)[i]
        event.terminal = True
        event.direction = -sigma
        return event

    def _break_event(self, i: int, sigma: int):
        fc = self.fc[i]

        def event(t, y, tau1, tau2, fp, m1, m2, *_):
            _, q2, qd1, qd2 = y.tolist()
            f = self.accel(q2, qd1, qd2, tau1, tau2, fp, m1, m2)[2 + i]
            return sigma * f - fc
        event.terminal = True
        event.direction = 1
        return event

    def decide(self, y, tau, fp, forced=(0, 0)) -> tuple[int, int]:
        """Return the one consistent friction mode at state ``y`` (the LCP of docs/model.md).

        Joints with nonzero velocity slide with the sign of the velocity. A joint at rest
        tries stuck first, then +1, then -1, so ties on the boundary go to stuck; ``forced``
        pins a joint whose holding torque just reached +-fc to slide that way.
        """
        _, q2, qd1, qd2 = (float(v) for v in y)
        cands = []
        for i, v in enumerate((qd1, qd2)):
            if v > 0.0:
                cands.append((1,))
            elif v < 0.0:
                cands.append((-1,))
            elif forced[i]:
                cands.append((forced[i],))
            else:
                cands.append((0, 1, -1))
        best, best_score = None, math.inf
        for m1 in cands[0]:
            for m2 in cands[1]:
                a = self.accel(q2, qd1, qd2, tau[0], tau[1], fp, m1, m2)
                score = 0.0
                for i, m in enumerate((m1, m2)):
                    v, acc, f = (qd1, qd2)[i], a[i], a[2 + i]
                    if m == 0:
                        # Exact, so that a stuck segment starts with its break events >= 0.
                        score += max(0.0, abs(f) - self.fc[i])
                    elif v == 0.0:
                        viol = -m * acc
                        score += viol if viol > _SLIDE_TOL else 0.0
                if score == 0.0:
                    return m1, m2
                if score < best_score:
                    best, best_score = (m1, m2), score
        return best
