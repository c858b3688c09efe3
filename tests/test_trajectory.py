"""Tests of the flower reference, its analytic derivatives, the kinematics and the joint references.

Finite-difference tolerance. A central difference with step h has truncation error
``h^2/6 max|f'''|`` and rounding error about ``eps max|f| / h``. Every term of the flower
is a product of r (|r| <= r0 + r1 = 0.2 m) and sinusoids at rates up to w_petal + w_turn
= 0.3 rad/s, so its k-th derivative is bounded by ``0.2 * 0.3^k`` (plus the constant
centre for k = 0): x = r0 cos(w_turn t) + r1/2 [cos((w_petal + w_turn) t) +
cos((w_petal - w_turn) t)] + cx, and likewise y. With h = 1e-2 s that gives <= 9.0e-8
for the velocity (k = 3; observed 2.9e-8) and <= 2.7e-8 for the acceleration (checked by
differencing the analytic velocity, k = 4; observed 8.1e-9), rounding being ~1e-13. The
tests use those bounds, computed by ``_fd_bound``, as the absolute tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest

from scara_cosim import nominal_parameters
from scara_cosim.model.kinematics import (
    forward_kinematics,
    inverse_kinematics,
    jacobian,
    jacobian_dot,
)
from scara_cosim.model.trajectory import (
    COLUMN_INDEX,
    COLUMNS,
    Q1D,
    Q2D_DDOT,
    XD,
    YD_DDOT,
    FlowerTrajectory,
    ReferenceTable,
)

P = nominal_parameters()
FLOWER = FlowerTrajectory()
T_GRID = np.linspace(0.0, 260.0, 26001)


def _fd_bound(k: int, h: float) -> float:
    amp = (FLOWER.r0 + FLOWER.r1) * (FLOWER.w_petal + FLOWER.w_turn) ** k
    return h**2 / 6.0 * amp + 10.0 * np.finfo(float).eps * 1.0 / h


def test_task_space_matches_paper_formula_and_start_point():
    p, _, _ = FLOWER.task_space(T_GRID)
    r = 0.1 + 0.1 * np.cos(0.25 * T_GRID)
    np.testing.assert_allclose(p[:, 0], r * np.cos(0.05 * T_GRID) + 0.4, rtol=0, atol=1e-15)
    np.testing.assert_allclose(p[:, 1], r * np.sin(0.05 * T_GRID) + 0.4, rtol=0, atol=1e-15)
    p0, v0, a0 = FLOWER.task_space(0.0)
    assert p0.shape == v0.shape == a0.shape == (2,)
    np.testing.assert_allclose(p0, [0.6, 0.4], rtol=0, atol=1e-15)


@pytest.mark.parametrize("h", [1e-2, 2e-2])
def test_analytic_derivatives_match_central_differences(h):
    t = T_GRID[1:-1:7]
    p_plus, v_plus, _ = FLOWER.task_space(t + h)
    p_minus, v_minus, _ = FLOWER.task_space(t - h)
    _, v, a = FLOWER.task_space(t)
    np.testing.assert_allclose(v, (p_plus - p_minus) / (2 * h), rtol=0, atol=_fd_bound(3, h))
    np.testing.assert_allclose(a, (v_plus - v_minus) / (2 * h), rtol=0, atol=_fd_bound(4, h))


def _annulus_points(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    rho = rng.uniform(P.l1 - P.l2 + 1e-6, P.l1 + P.l2 - 1e-6, n)
    phi = rng.uniform(-np.pi, np.pi, n)
    return rho * np.cos(phi), rho * np.sin(phi)


def test_fk_of_ik_is_identity_and_elbow_branch():
    x, y = _annulus_points(20000, seed=3)
    q = inverse_kinematics(x, y, P)
    assert q.shape == (20000, 2)
    assert np.all((q[:, 1] > 0.0) & (q[:, 1] < np.pi))
    np.testing.assert_allclose(forward_kinematics(q, P), np.stack((x, y), axis=1),
                               rtol=0, atol=1e-12)


def test_ik_of_fk_recovers_branch_angles():
    rng = np.random.default_rng(5)
    q = np.stack((rng.uniform(-np.pi, np.pi, 5000), rng.uniform(0.05, np.pi - 0.05, 5000)), axis=1)
    p = forward_kinematics(q, P)
    back = inverse_kinematics(p[:, 0], p[:, 1], P)
    dq = np.angle(np.exp(1j * (back - q)))  # compare angles modulo 2 pi
    np.testing.assert_allclose(dq, 0.0, rtol=0, atol=1e-10)


@pytest.mark.parametrize(("x", "y"), [(0.81, 0.0), (0.0, 0.05), (np.nan, 0.3)])
def test_ik_out_of_reach_raises(x, y):
    with pytest.raises(ValueError, match="outside the reachable annulus"):
        inverse_kinematics(x, y, P)


def test_ik_accepts_boundary_points():
    q = inverse_kinematics(np.array([P.l1 + P.l2, 0.0]), np.array([0.0, P.l1 - P.l2]), P)
    np.testing.assert_allclose(q, [[0.0, 0.0], [np.pi / 2, np.pi]], rtol=0, atol=1e-7)


def test_jacobian_and_its_derivative_match_finite_differences():
    rng = np.random.default_rng(11)
    q = rng.uniform(-3, 3, (50, 2))
    qd = rng.uniform(-2, 2, (50, 2))
    h = 1e-6
    jac = jacobian(q, P)
    for j in range(2):
        dq = np.zeros(2)
        dq[j] = h
        fd = (forward_kinematics(q + dq, P) - forward_kinematics(q - dq, P)) / (2 * h)
        np.testing.assert_allclose(jac[:, :, j], fd, rtol=0, atol=1e-9)
    fd_dot = (jacobian(q + h * qd, P) - jacobian(q - h * qd, P)) / (2 * h)
    np.testing.assert_allclose(jacobian_dot(q, qd, P), fd_dot, rtol=0, atol=1e-8)


def test_joint_references_reproduce_task_space_references():
    table = FLOWER.joint_references(T_GRID, P)
    assert table.rows.shape == (T_GRID.size, 12)
    q = table.rows[:, 0:2]
    qd = table.rows[:, 2:4]
    qdd = table.rows[:, 4:6]
    p, v, a = FLOWER.task_space(T_GRID)
    np.testing.assert_allclose(table.rows[:, XD:YD_DDOT + 1], np.hstack((p, v, a)), rtol=0, atol=0)
    assert np.all((q[:, 1] > 0.0) & (q[:, 1] < np.pi))
    jac = jacobian(q, P)
    np.testing.assert_allclose(forward_kinematics(q, P), p, rtol=0, atol=1e-10)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", jac, qd), v, rtol=0, atol=1e-10)
    acc = np.einsum("nij,nj->ni", jac, qdd) + np.einsum("nij,nj->ni", jacobian_dot(q, qd, P), qd)
    np.testing.assert_allclose(acc, a, rtol=0, atol=1e-10)


def test_joint_reference_derivatives_are_consistent():
    # The joint rates must also be the time derivatives of the joint angles; the central
    # difference of the table on a 1 ms grid is accurate to about 1e-9 here.
    h = 1e-3
    t = np.arange(0.0, 130.0, h)
    table = FLOWER.joint_references(t, P)
    q, qd, qdd = table.rows[:, 0:2], table.rows[:, 2:4], table.rows[:, 4:6]
    np.testing.assert_allclose(qd[1:-1], (q[2:] - q[:-2]) / (2 * h), rtol=0, atol=1e-8)
    np.testing.assert_allclose(qdd[1:-1], (qd[2:] - qd[:-2]) / (2 * h), rtol=0, atol=1e-8)


def test_reference_table_columns_and_accessors():
    assert len(COLUMNS) == 12 and len(set(COLUMNS)) == 12
    assert [COLUMN_INDEX[c] for c in COLUMNS] == list(range(12))
    assert (Q1D, Q2D_DDOT, XD, YD_DDOT) == (0, 5, 6, 11)
    table = FLOWER.joint_references(T_GRID[:100], P)
    for name in COLUMNS:
        np.testing.assert_array_equal(table.column(name), table.rows[:, COLUMN_INDEX[name]])
    with pytest.raises(KeyError, match="no reference column"):
        table.column("q3d")
    assert len(table) == 100
    assert table.rows_as_lists()[3] == table.rows[3].tolist()
    np.testing.assert_array_equal(FLOWER.reference_row(T_GRID[3], P), table.rows[3])
    with pytest.raises(ValueError, match="shape"):
        ReferenceTable(t=np.zeros(3), rows=np.zeros((3, 11)))
