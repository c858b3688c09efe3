"""Shared pytest fixtures: the cached reference solution of the accuracy case, the built FMUs, the controller FMUs, a Dask cluster on localhost."""

import pytest

from references import reference_plant as rp
from support.processes import local_dask_cluster


@pytest.fixture(scope="session")
def accuracy_reference_full():
    """Return the :class:`references.reference_plant.ReferenceResult` of the 10 s accuracy case."""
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
    from support import fmu_util

    return fmu_util.open_fmu(str(fmu_path))


@pytest.fixture(scope="session", params=[2, 3], ids=["fmi2", "fmi3"])
def any_fmu_path(request):
    """The built FMU of each FMI version in turn, for the tests that must hold for both."""
    from scara_cosim.fmi.build import built_fmu

    return built_fmu(request.param)


@pytest.fixture(scope="session")
def any_fmu_files(any_fmu_path):
    """The extracted FMU of each FMI version in turn (see fmu_util.FmuFiles)."""
    from support import fmu_util

    return fmu_util.open_fmu(str(any_fmu_path))


@pytest.fixture(scope="session")
def fmi3_files():
    """The extracted FMI 3.0 FMU, build/ScaraSR800_fmi3.fmu (see fmu_util.FmuFiles)."""
    from support import fmu_util
    from scara_cosim.fmi.build import built_fmu

    return fmu_util.open_fmu(str(built_fmu(3)))


def pytest_collection_modifyitems(items):
    """Under pytest-xdist (``./dev.sh test`` runs the suite in parallel processes), the tests
    that read the session's quick reproduction share one process, so it runs once."""
    for item in items:
        if "quick_reproduction" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.xdist_group("quick_reproduction"))


@pytest.fixture(scope="session")
def quick_reproduction(tmp_path_factory):
    """The output folder of one quick ``reproduce`` (about 40 s), shared by every test that
    only reads it (the report's files, the result files' listing, the report in a browser)."""
    from scara_cosim.app.cli import main

    out = tmp_path_factory.mktemp("reproduce")
    assert main(["reproduce", "--out", str(out), "--quick", "--quiet"]) == 0
    return out


@pytest.fixture(scope="session")
def controller_fmus(tmp_path_factory):
    """``controller_fmus(variant="feedthrough", fmi_version=2)``: the path of that PD
    controller FMU (support.controller_fmus), built once per session on first request.

    Skips the test when no C compiler is on PATH.
    """
    from support import controller_fmus as cf

    if cf.c_compiler() is None:
        pytest.skip("no C compiler (cc or gcc) on PATH: the controller FMUs are built from C")
    return cf.ControllerFmus(tmp_path_factory.mktemp("controller_fmus"))


@pytest.fixture
def dask_cluster(tmp_path):
    """A Dask cluster on localhost as a user starts one: ``dask scheduler`` and two ``dask
    worker`` processes; the connected client."""
    with local_dask_cluster(tmp_path) as client:
        yield client
