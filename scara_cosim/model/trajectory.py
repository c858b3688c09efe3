"""The five-petal flower reference (docs/experiments.md) and its joint-space references."""

from __future__ import annotations

import dataclasses
from types import MappingProxyType

import numpy as np

from .kinematics import inverse_kinematics, jacobian, jacobian_dot
from .parameters import PlantParameters

__all__ = [
    "COLUMNS",
    "COLUMN_INDEX",
    "Q1D", "Q2D", "Q1D_DOT", "Q2D_DOT", "Q1D_DDOT", "Q2D_DDOT",
    "XD", "YD", "XD_DOT", "YD_DOT", "XD_DDOT", "YD_DDOT",
    "ReferenceTable",
    "FlowerTrajectory",
]

#: Column names of :attr:`ReferenceTable.rows`, in order. This is the one definition of
#: the row layout; controllers index rows with the constants below.
COLUMNS = (
    "q1d", "q2d", "q1d_dot", "q2d_dot", "q1d_ddot", "q2d_ddot",
    "xd", "yd", "xd_dot", "yd_dot", "xd_ddot", "yd_ddot",
)
# Unpacking range(len(COLUMNS)) fails at import if a name is added to one list only.
(
    Q1D, Q2D, Q1D_DOT, Q2D_DOT, Q1D_DDOT, Q2D_DDOT,
    XD, YD, XD_DOT, YD_DOT, XD_DDOT, YD_DDOT,
) = range(len(COLUMNS))
COLUMN_INDEX = MappingProxyType(dict(zip(COLUMNS, range(len(COLUMNS)))))


@dataclasses.dataclass(frozen=True)
class ReferenceTable:
    """Joint and task-space references sampled on a time grid.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Time grid in s.
    rows : ndarray, shape (N, 12)
        One row per time, columns as :data:`COLUMNS`.
    """

    t: np.ndarray
    rows: np.ndarray

    def __post_init__(self) -> None:
        if self.rows.ndim != 2 or self.rows.shape[1] != len(COLUMNS):
            raise ValueError(f"rows must have shape (N, {len(COLUMNS)}), got {self.rows.shape}")
        if self.t.shape != (self.rows.shape[0],):
            raise ValueError(f"t has shape {self.t.shape}, rows has {self.rows.shape[0]} rows")

    def __len__(self) -> int:
        return self.rows.shape[0]

    def column(self, name: str) -> np.ndarray:
        """Return the column called ``name`` (one of :data:`COLUMNS`) as a view.

        Raises
        ------
        KeyError
            If ``name`` is not a column.
        """
        try:
            return self.rows[:, COLUMN_INDEX[name]]
        except KeyError:
            raise KeyError(f"no reference column {name!r}; columns are {COLUMNS}") from None

    def rows_as_lists(self) -> list[list[float]]:
        """Rows as lists of Python floats: the cheap form to hand to ``Controller.torque``.

        Indexing a numpy row yields numpy scalars, whose arithmetic is several times
        slower than that of floats in a per-step control law.
        """
        return self.rows.tolist()


@dataclasses.dataclass(frozen=True)
class FlowerTrajectory:
    """Flower ``r = r0 + r1 cos(w_petal t)``, ``p = center + r (cos w_turn t, sin w_turn t)``.

    The defaults give the paper's five-petal flower (w_petal / w_turn = 5).

    Parameters
    ----------
    r0 : float
        Mean radius in m.
    r1 : float
        Radius amplitude in m.
    w_petal : float
        Angular rate of the radius oscillation in rad/s.
    w_turn : float
        Angular rate of the polar angle in rad/s.
    center : tuple of float
        Centre (x, y) of the flower in m.

    See Also
    --------
    scara_cosim.sim.simulate : runs a controller along it.

    Examples
    --------
    >>> import numpy as np
    >>> from scara_cosim.model import FlowerTrajectory
    >>> flower = FlowerTrajectory()
    >>> position, velocity, acceleration = flower.task_space(np.array([0.0, 1.0]))
    >>> position[0]
    array([0.6, 0.4])
    """

    r0: float = 0.1
    r1: float = 0.1
    w_petal: float = 0.25
    w_turn: float = 0.05
    center: tuple[float, float] = (0.4, 0.4)

    def task_space(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Desired position, velocity and acceleration, with analytic derivatives.

        Parameters
        ----------
        t : array_like
            Time(s) in s.

        Returns
        -------
        p, v, a : ndarray, each shape t.shape + (2,)
            (x, y) position in m, velocity in m/s and acceleration in m/s2.
        """
        t = np.asarray(t, dtype=float)
        wp, wt = self.w_petal, self.w_turn
        cp, sp = np.cos(wp * t), np.sin(wp * t)
        ct, st = np.cos(wt * t), np.sin(wt * t)
        r = self.r0 + self.r1 * cp
        dr = -self.r1 * wp * sp
        ddr = -self.r1 * wp * wp * cp
        # Product rule on r(t) * (cos, sin)(wt t).
        x = r * ct + self.center[0]
        y = r * st + self.center[1]
        dx = dr * ct - r * wt * st
        dy = dr * st + r * wt * ct
        ddx = ddr * ct - 2.0 * dr * wt * st - r * wt * wt * ct
        ddy = ddr * st + 2.0 * dr * wt * ct - r * wt * wt * st
        return (
            np.stack((x, y), axis=-1),
            np.stack((dx, dy), axis=-1),
            np.stack((ddx, ddy), axis=-1),
        )

    def joint_references(self, t_grid: np.ndarray, params: PlantParameters) -> ReferenceTable:
        """Joint references on a whole time grid at once.

        ``q_d = IK(p_d)``, ``qd_d = J^-1 pd_dot``, ``qdd_d = J^-1 (pd_ddot - Jdot qd_d)``.

        Parameters
        ----------
        t_grid : array_like, shape (N,)
            Time grid in s.
        params : PlantParameters
            Link lengths for the kinematics.

        Returns
        -------
        ReferenceTable

        Raises
        ------
        ValueError
            If a reference point is out of reach or at a singularity (q2 = 0 or pi).
        """
        t = np.atleast_1d(np.asarray(t_grid, dtype=float))
        if t.ndim != 1:
            raise ValueError(f"t_grid must be one-dimensional, got shape {t.shape}")
        p, v, a = self.task_space(t)
        q = inverse_kinematics(p[:, 0], p[:, 1], params)
        jac = jacobian(q, params)
        det = jac[:, 0, 0] * jac[:, 1, 1] - jac[:, 0, 1] * jac[:, 1, 0]
        if np.any(det == 0.0):
            raise ValueError("reference passes through a kinematic singularity (q2 = 0 or pi)")
        qd = _solve2(jac, det, v)
        qdd = _solve2(jac, det, a - np.einsum("nij,nj->ni", jacobian_dot(q, qd, params), qd))
        rows = np.empty((t.size, len(COLUMNS)))
        rows[:, [Q1D, Q2D]] = q
        rows[:, [Q1D_DOT, Q2D_DOT]] = qd
        rows[:, [Q1D_DDOT, Q2D_DDOT]] = qdd
        rows[:, [XD, YD]] = p
        rows[:, [XD_DOT, YD_DOT]] = v
        rows[:, [XD_DDOT, YD_DDOT]] = a
        return ReferenceTable(t=t, rows=rows)

    def reference_row(self, t: float, params: PlantParameters) -> np.ndarray:
        """One row (length 12) of :meth:`joint_references` at a single time ``t``."""
        return self.joint_references(np.array([float(t)]), params).rows[0]


def _solve2(jac: np.ndarray, det: np.ndarray, b: np.ndarray) -> np.ndarray:
    # Cramer's rule on every 2x2 system of the grid at once.
    x1 = (jac[:, 1, 1] * b[:, 0] - jac[:, 0, 1] * b[:, 1]) / det
    x2 = (jac[:, 0, 0] * b[:, 1] - jac[:, 1, 0] * b[:, 0]) / det
    return np.stack((x1, x2), axis=-1)
