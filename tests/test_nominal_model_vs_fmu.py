"""The controllers' nominal model (Python M, C, f) against the FMU's model-exchange derivatives."""

import ctypes

import numpy as np
import pytest

from support import fmu_util
from scara_cosim.model.parameters import nominal_parameters
from scara_cosim.model.dynamics import NominalModel, forward_dynamics

RTOL = 1e-12  # stated: relative, per component (absolute floor 1e-12 rad/s^2 near zero)


def _fmu_qdd(files, z):
    """der(qd1), der(qd2) of a fresh ME instance started at state z[:4] with torques z[4:]."""
    start = dict(zip(("q1", "q2", "qd1", "qd2", "tau1", "tau2"), (float(v) for v in z)))
    fmu = fmu_util.instantiate(files, "me", start)
    dx = (ctypes.c_double * 4)()
    fmu.getDerivatives(dx, 4)
    fmu.terminate()
    fmu.freeInstance()
    return np.array(dx[2:])


@pytest.fixture(scope="module")
def samples():
    rng = np.random.default_rng(2024)
    z = np.empty((50, 6))
    z[:, 0] = rng.uniform(-np.pi, np.pi, 50)
    z[:, 1] = rng.uniform(-np.pi, np.pi, 50)
    # moving joints: sliding friction, where the nominal model and the plant must agree
    z[:, 2:4] = rng.uniform(0.01, 4.0, (50, 2)) * rng.choice([-1.0, 1.0], (50, 2))
    z[:, 4:6] = rng.uniform(-30.0, 30.0, (50, 2))
    return z


def test_vectorised_nominal_model_equals_fmu(fmu_files, samples):
    params = nominal_parameters()
    for z in samples:
        expected = _fmu_qdd(fmu_files, z)
        got = forward_dynamics(z[:2], z[2:4], z[4:], params)
        np.testing.assert_allclose(got, expected, rtol=RTOL, atol=1e-12)


def test_scalar_nominal_model_equals_fmu(fmu_files, samples):
    model = NominalModel(nominal_parameters())
    for z in samples:
        expected = _fmu_qdd(fmu_files, z)
        got = model.forward_dynamics(z[1], z[2], z[3], z[4], z[5])
        np.testing.assert_allclose(got, expected, rtol=RTOL, atol=1e-12)
