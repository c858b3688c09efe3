"""Planar kinematics of the two-link SR-800 arm (docs/model.md), vectorised with numpy."""

from __future__ import annotations

import numpy as np

from .parameters import PlantParameters

__all__ = [
    "forward_kinematics",
    "jacobian",
    "jacobian_dot",
    "inverse_kinematics",
    "IK_REACH_TOL",
]

#: Relative slack on the reach test of :func:`inverse_kinematics`: a point this close
#: outside the annulus l1 - l2 <= |p| <= l1 + l2 is treated as on its boundary, so that
#: rounding on a boundary point does not raise.
IK_REACH_TOL = 1e-12


def _split(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (2,):
        raise ValueError(f"joint array must have a last axis of length 2, got shape {q.shape}")
    return q[..., 0], q[..., 1]


def forward_kinematics(q: np.ndarray, params: PlantParameters) -> np.ndarray:
    """End-effector position p = (x, y) for joint angles q (paper eq. 1).

    Parameters
    ----------
    q : array_like, shape (..., 2)
        Joint angles (q1, q2) in rad.
    params : PlantParameters
        Supplies the link lengths ``l1`` and ``l2``.

    Returns
    -------
    ndarray, shape (..., 2)
        Position (x, y) in m.

    See Also
    --------
    inverse_kinematics : joint angles of a tool position.
    jacobian : the derivative of this map.

    Examples
    --------
    >>> import numpy as np
    >>> from scara_cosim.model import forward_kinematics, nominal_parameters
    >>> forward_kinematics(np.array([0.0, np.pi / 2]), nominal_parameters())
    array([0.445, 0.355])
    """
    q1, q2 = _split(q)
    q12 = q1 + q2
    x = params.l1 * np.cos(q1) + params.l2 * np.cos(q12)
    y = params.l1 * np.sin(q1) + params.l2 * np.sin(q12)
    return np.stack((x, y), axis=-1)


def jacobian(q: np.ndarray, params: PlantParameters) -> np.ndarray:
    """Jacobian J(q) = dp/dq (paper eq. 5).

    Parameters
    ----------
    q : array_like, shape (..., 2)
        Joint angles in rad.
    params : PlantParameters
        Supplies ``l1`` and ``l2``.

    Returns
    -------
    ndarray, shape (..., 2, 2)
        ``J[..., i, j] = d p_i / d q_j``.
    """
    q1, q2 = _split(q)
    l1, l2 = params.l1, params.l2
    s1, c1 = np.sin(q1), np.cos(q1)
    s12, c12 = np.sin(q1 + q2), np.cos(q1 + q2)
    row0 = np.stack((-(l1 * s1 + l2 * s12), -l2 * s12), axis=-1)
    row1 = np.stack((l1 * c1 + l2 * c12, l2 * c12), axis=-1)
    return np.stack((row0, row1), axis=-2)


def jacobian_dot(q: np.ndarray, qd: np.ndarray, params: PlantParameters) -> np.ndarray:
    """Time derivative of the Jacobian along the motion (q, qd).

    Parameters
    ----------
    q, qd : array_like, shape (..., 2)
        Joint angles (rad) and velocities (rad/s).
    params : PlantParameters
        Supplies ``l1`` and ``l2``.

    Returns
    -------
    ndarray, shape (..., 2, 2)
        dJ/dt, so that the Cartesian acceleration is ``J qdd + Jdot qd``.
    """
    q1, q2 = _split(q)
    w1, w2 = _split(qd)
    w12 = w1 + w2
    l1, l2 = params.l1, params.l2
    s1, c1 = np.sin(q1), np.cos(q1)
    s12, c12 = np.sin(q1 + q2), np.cos(q1 + q2)
    row0 = np.stack((-(l1 * c1 * w1 + l2 * c12 * w12), -l2 * c12 * w12), axis=-1)
    row1 = np.stack((-(l1 * s1 * w1 + l2 * s12 * w12), -l2 * s12 * w12), axis=-1)
    return np.stack((row0, row1), axis=-2)


def inverse_kinematics(x: np.ndarray, y: np.ndarray, params: PlantParameters) -> np.ndarray:
    """Joint angles reaching (x, y) on the elbow branch q2 in [0, pi] (docs/model.md).

    ``q2 = acos((x^2 + y^2 - l1^2 - l2^2) / (2 l1 l2))`` and
    ``q1 = atan2(y, x) - atan2(l2 sin q2, l1 + l2 cos q2)``. q2 is strictly inside
    (0, pi) for every point strictly inside the reachable annulus.

    Parameters
    ----------
    x, y : array_like
        Cartesian coordinates in m; broadcast against each other.
    params : PlantParameters
        Supplies ``l1`` and ``l2``.

    Returns
    -------
    ndarray, shape broadcast(x, y).shape + (2,)
        Joint angles (q1, q2) in rad, q1 in (-2 pi, pi].

    Raises
    ------
    ValueError
        If a point is outside the reachable annulus (beyond :data:`IK_REACH_TOL`).
    """
    x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    l1, l2 = params.l1, params.l2
    cos_q2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    bad = ~(np.abs(cos_q2) <= 1.0 + IK_REACH_TOL)  # also catches NaN
    if np.any(bad):
        idx = np.flatnonzero(bad)[0]
        raise ValueError(
            f"point ({x.flat[idx]!r}, {y.flat[idx]!r}) is outside the reachable annulus "
            f"[{abs(l1 - l2)}, {l1 + l2}] m"
        )
    q2 = np.arccos(np.clip(cos_q2, -1.0, 1.0))
    q1 = np.arctan2(y, x) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    return np.stack((q1, q2), axis=-1)
