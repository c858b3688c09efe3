"""Analytic directional derivatives of both FMUs against central finite differences."""

import ctypes

import numpy as np
import pytest

from support import fmu_util

KNOWNS = ("q1", "q2", "qd1", "qd2", "tau1", "tau2")
DERIVATIVES = ("der(q1)", "der(q2)", "der(qd1)", "der(qd2)")
OUTPUTS = ("x", "y")
# Stated tolerance: relative 1e-6 on each entry (absolute floor 1e-6 times the row scale).
RTOL = 1e-6
FD_STEP = 1e-6


class _MeProbe:
    """A model-exchange instance initialised at one state and input (modes follow from it)."""

    def __init__(self, files, z, extra_start=None):
        self.files = files
        start = dict(zip(KNOWNS, (float(v) for v in z)))
        start.update(extra_start or {})
        self.fmu = fmu_util.instantiate(files, "me", start)
        self.fmu.newDiscreteStates()
        self.fmu.enterContinuousTimeMode()
        self.x = np.zeros(4)

    def put(self, z):
        self.x[:] = z[:4]
        self.fmu.setContinuousStates(self.x.ctypes.data_as(ctypes.POINTER(
            ctypes.c_double)), 4)
        self.fmu.setReal([self.files.vr["tau1"], self.files.vr["tau2"]], list(z[4:]))

    def values(self, z):
        self.put(z)
        derivs = self.fmu.getReal([self.files.vr[n] for n in DERIVATIVES])
        outs = self.fmu.getReal([self.files.vr[n] for n in OUTPUTS])
        return np.array(derivs + outs)

    def jacobian(self):
        unknown = [self.files.vr[n] for n in DERIVATIVES + OUTPUTS]
        cols = []
        for j in range(len(KNOWNS)):
            seed = [1.0 if i == j else 0.0 for i in range(len(KNOWNS))]
            cols.append(self.fmu.getDirectionalDerivative(
                unknown, [self.files.vr[n] for n in KNOWNS], seed))
        return np.array(cols).T

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def _random_points(n, seed=11):
    rng = np.random.default_rng(seed)
    pts = np.empty((n, 6))
    pts[:, 0] = rng.uniform(-np.pi, np.pi, n)
    pts[:, 1] = rng.uniform(-2.8, 2.8, n)
    # velocities kept away from 0 so the finite differences stay in one friction mode
    pts[:, 2:4] = rng.uniform(0.05, 3.0, (n, 2)) * rng.choice([-1.0, 1.0], (n, 2))
    pts[:, 4:6] = rng.uniform(-20.0, 20.0, (n, 2))
    return pts


@pytest.mark.parametrize("friction_eps", [0.0, 0.2], ids=["sign", "tanh"])
def test_directional_derivatives_match_central_differences(any_fmu_files, friction_eps):
    worst = 0.0
    for z in _random_points(50):
        probe = _MeProbe(any_fmu_files, z, {"friction_eps": friction_eps})
        try:
            analytic = probe.jacobian()
            fd = np.empty_like(analytic)
            for j in range(6):
                h = FD_STEP * max(1.0, abs(z[j]))
                up, down = z.copy(), z.copy()
                up[j] += h
                down[j] -= h
                fd[:, j] = (probe.values(up) - probe.values(down)) / (2 * h)
        finally:
            probe.close()
        scale = np.maximum(1.0, np.abs(analytic).max(axis=1, keepdims=True))
        worst = max(worst, (np.abs(analytic - fd) / scale).max())
        np.testing.assert_allclose(analytic, fd, rtol=RTOL, atol=RTOL * scale.max())
    assert worst < RTOL


def test_stuck_joint_rows_are_zero(any_fmu_files):
    """While joint 2 is stuck its acceleration does not move with anything."""
    # |tau2| < fc2 holds joint 2; tau1 = 3 N.m > fc1 moves joint 1
    probe = _MeProbe(any_fmu_files, np.array([0.0, 0.4, 0.0, 0.0, 3.0, 0.5]))
    try:
        jac = probe.jacobian()
        np.testing.assert_array_equal(jac[3], np.zeros(6))
        assert jac[2, 4] > 0  # joint 1 slides and responds to tau1
    finally:
        probe.close()
