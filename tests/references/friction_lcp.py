"""The stick/slip decision at one instant solved exactly, and random states that probe it."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

__all__ = ["Decision", "Problem", "exact_decision", "margins", "random_states", "tie_tolerance"]

EPS = 2.0 ** -52
STUCK = 0


@dataclass(frozen=True)
class Problem:
    """One instant as the FMU sees it: M = [[m11, m12], [m12, m22]], r = tau - C(q, qd) qd,
    the Coulomb levels, which joints are decided (velocity 0) and the modes of the others."""

    m11: float
    m12: float
    m22: float
    r: tuple[float, float]
    fc: tuple[float, float]
    decided: tuple[bool, bool]
    fixed_modes: tuple[int, int]


@dataclass(frozen=True)
class Decision:
    modes: tuple[int, int]
    margin: float  # the smallest distance of a decided joint from its switching threshold


def _accelerations(p: Problem, modes):
    """Exact qdd and holding torques in the given modes (Fractions)."""
    m = (Fraction(p.m11), Fraction(p.m12), Fraction(p.m22))
    r = [Fraction(x) for x in p.r]
    f = [Fraction(p.fc[i]) * modes[i] for i in range(2)]
    g = [r[i] - f[i] for i in range(2)]
    qdd, hold = [Fraction(0), Fraction(0)], [Fraction(0), Fraction(0)]
    stuck = [modes[i] == STUCK for i in range(2)]
    diag = (m[0], m[2])
    if not stuck[0] and not stuck[1]:
        det = m[0] * m[2] - m[1] * m[1]
        qdd = [(m[2] * g[0] - m[1] * g[1]) / det, (m[0] * g[1] - m[1] * g[0]) / det]
    elif stuck[0] and stuck[1]:
        hold = r
    else:
        i = 0 if stuck[0] else 1
        j = 1 - i
        qdd[j] = g[j] / diag[j]
        hold[i] = r[i] - m[1] * qdd[j]
    return qdd, hold


def margins(p: Problem, modes) -> list[Fraction]:
    """For each decided joint, how far the mode set is inside its condition (exactly).

    Stuck: fc - |hold|. Sliding with sign s: s * qdd times the joint's effective inertia,
    which is the amount by which the holding torque it would need exceeds fc. Negative
    means the condition is violated.
    """
    qdd, hold = _accelerations(p, modes)
    m = (Fraction(p.m11), Fraction(p.m12), Fraction(p.m22))
    out = []
    for i in range(2):
        if not p.decided[i]:
            continue
        if modes[i] == STUCK:
            out.append(Fraction(p.fc[i]) - abs(hold[i]))
        else:
            j = 1 - i
            diag_i, diag_j = (m[0], m[2]) if i == 0 else (m[2], m[0])
            effective = diag_i - m[1] * m[1] / diag_j if modes[j] != STUCK else diag_i
            out.append(modes[i] * qdd[i] * effective)
    return out


def exact_decision(p: Problem) -> Decision:
    """The unique consistent mode set, found by trying all of them in exact arithmetic.

    A stuck joint needs |hold| <= fc, a sliding one an acceleration strictly in its sliding
    direction (a zero acceleration at |hold| = fc is the stuck mode).
    """
    options = [(STUCK, 1, -1) if p.decided[i] else (p.fixed_modes[i],) for i in range(2)]
    found = []
    for modes in itertools.product(*options):
        ms = margins(p, modes)
        ok = all(m >= 0 if modes[i] == STUCK else m > 0
                 for m, i in zip(ms, [i for i in range(2) if p.decided[i]]))
        if ok:
            found.append(Decision(tuple(modes), float(min(ms))))
    if len(found) != 1:
        raise AssertionError(f"{len(found)} consistent mode sets for {p}: the problem "
                             "should have exactly one")
    return found[0]


def tie_tolerance(p: Problem) -> float:
    """Rounding-level band (N.m) around a threshold inside which either side is a tie.

    64 ulps of the torques that enter a holding torque, scaled by the coupling M12/M_jj
    through which the other joint's net torque enters it.
    """
    coupling = 1.0 + abs(p.m12) / min(p.m11, p.m22)
    scale = (abs(p.r[0]) + abs(p.r[1]) + p.fc[0] + p.fc[1]) * coupling
    return 64.0 * EPS * max(scale, 1.0)


def _coriolis(c, q2, qd1, qd2):
    s2 = math.sin(q2)
    return ((c["C11_0"] - c["C11_s2"] * s2 * qd2) * qd1 - c["C12_s2"] * s2 * (qd1 + qd2) * qd2,
            c["C21_s2"] * s2 * qd1 * qd1 + c["C22_0"] * qd2)


def _inertia(c, fp, q2):
    c2 = math.cos(q2)
    return (c["M11_0"] + c["M11_c2"] * c2, c["M12_0"] * fp + c["M12_c2"] * c2, c["M22_0"] * fp)


def _push_to_tie(rng, c, fp, fc, x, tau, modes):
    """Shift one torque so that one of the decision's thresholds lies within ulps."""
    m = _inertia(c, fp, x[1])
    cqd = _coriolis(c, x[1], x[2], x[3])
    diag = (m[0], m[2])
    zero = [x[2] == 0.0, x[3] == 0.0]
    i = int(rng.integers(2)) if all(zero) else zero.index(True)
    j = 1 - i
    target = float(rng.choice([-1.0, 1.0])) * fc[i] * (1.0 + int(rng.integers(-4, 5)) * EPS)
    if zero[j] and rng.random() < 1 / 3:
        tau[i] = target + cqd[i]  # the both-held boundary: |tau_i - (C qd)_i| = fc_i
        return
    # joint j slides (it moves, or it is released from rest), joint i is held: the holding
    # torque of i with j sliding sits at +-fc_i
    s_j = modes[j] if not zero[j] else float(rng.choice([-1.0, 1.0]))
    hold_i = tau[i] - cqd[i] - m[1] * (tau[j] - cqd[j] - s_j * fc[j]) / diag[j]
    tau[i] += target - hold_i


def random_states(n: int, seed: int, nominal: dict[str, float]):
    """Yield (parameters, state, torques, modes) for n random instants with a joint at rest.

    Inertia coefficients within 0.5 to 1.5 times nominal, FP in (0.2, 3), Coulomb levels
    within 0 to 2 times nominal (one in ten exactly 0), torques within +-40 N.m, and in
    three cases of five one torque set so that a threshold of the decision is within a few
    ulps: the ties the decision must resolve one stated way.
    """
    rng = np.random.default_rng(seed)
    names = ("M11_0", "M11_c2", "M12_0", "M12_c2", "M22_0")
    for _ in range(n):
        c = {k: nominal[k] for k in ("C11_0", "C11_s2", "C12_s2", "C21_s2", "C22_0")}
        c.update({k: nominal[k] * rng.uniform(0.5, 1.5) for k in names})
        fp = rng.uniform(0.2, 3.0)
        fc = [0.0 if rng.random() < 0.1 else nominal[k] * rng.uniform(0.0, 2.0)
              for k in ("fc1", "fc2")]
        pattern = int(rng.integers(3))  # both at rest, joint 1 at rest, joint 2 at rest
        qd = [0.0, 0.0]
        if pattern:
            moving = 2 - pattern
            qd[moving] = float(rng.choice([-1.0, 1.0])) * 10.0 ** rng.uniform(-4, 0.5)
        x = [rng.uniform(-math.pi, math.pi), rng.uniform(-math.pi, math.pi), *qd]
        modes = [int(rng.integers(-1, 2)) if v == 0.0 else (1 if v > 0 else -1) for v in qd]
        tau = [rng.uniform(-40.0, 40.0), rng.uniform(-40.0, 40.0)]
        if rng.random() < 0.6:
            _push_to_tie(rng, c, fp, fc, x, tau, modes)
        yield {**c, "fc1": fc[0], "fc2": fc[1], "FP": fp}, x, tau, modes
