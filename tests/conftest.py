"""Shared pytest fixtures: the cached reference solution of the FMU accuracy case, and the built FMU."""

import pytest

import reference_plant as rp


@pytest.fixture(scope="session")
def accuracy_reference_full():
    """Return the :class:`reference_plant.ReferenceResult` of the 10 s accuracy case."""
    case = rp.ACCURACY_CASE
    return rp.simulate_reference_full(rp.accuracy_case_torque, case["t_end"], case["dt"],
                                      case["q0"], case["qd0"])


@pytest.fixture(scope="session")
def accuracy_reference(accuracy_reference_full):
    """Return ``(t, states)`` of the 10 s accuracy case, states as (q1, q2, qd1, qd2)."""
    return accuracy_reference_full.t, accuracy_reference_full.states


@pytest.fixture(scope="session")
def fmu_path():
    """Return the path of the built FMU (built now if missing or stale)."""
    from scara_cosim.fmi.build import fmu_path as locate

    return locate()


@pytest.fixture(scope="session")
def fmu_files(fmu_path):
    """Return the extracted FMU with its model description (see fmu_util.FmuFiles)."""
    import fmu_util

    return fmu_util.open_fmu(str(fmu_path))
