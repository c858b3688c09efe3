"""Shared pytest fixtures: the cached reference solution of the accuracy case, the built FMUs, the controller FMUs, the shared quick reproductions, a Dask cluster on localhost."""

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import pytest

from references import reference_plant as rp
from support.processes import local_dask_cluster

ROOT = Path(__file__).resolve().parents[1]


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


#: Session fixtures that each run a quick reproduction, and the xdist group of each: under
#: pytest-xdist (``./dev.sh test`` runs the suite in parallel processes) the tests reading
#: one share a process, so it runs once; the tuned one is read beside the plain one
#: (tests/test_report.py), so those two share a group.
SHARED_RUNS = {"quick_reproduction": "quick_reproduction",
               "tuned_reproduction": "quick_reproduction",
               "foreign_reproduction": "foreign_reproduction"}


def _xdist_group(item) -> str | None:
    """The group of a test that shares an expensive fixture: the shared run's name, or its
    module's path when it uses a module-scoped fixture of its own module."""
    names = getattr(item, "fixturenames", ())
    for name, group in SHARED_RUNS.items():
        if name in names:
            return group
    module = item.nodeid.split("::", 1)[0]
    for name in names:
        defs = item._fixtureinfo.name2fixturedefs.get(name, ())
        if defs and defs[-1].scope in ("module", "class") and defs[-1].baseid == module:
            return module
    return None


#: Modules with single tests of 8 s or more on a 2-core machine (``--durations``), besides
#: those marked slow: with them, sent out before the other single tests, so the suite ends
#: on short ones and neither process idles while the other finishes a long one.
LONG_FIRST = ("test_tune.py", "test_cli_interrupts.py", "test_output_folder.py",
              "test_study_partial_results.py", "test_fmu_only_studies.py",
              "test_fmu_resolution.py", "test_sweep_crash.py", "test_cli_failures.py",
              "test_terminal.py")


def _long(module: list) -> bool:
    return (module[0].path.name in LONG_FIRST
            or any(item.get_closest_marker("slow") for item in module))


def pytest_collection_modifyitems(items):
    """Each user of a shared run, and each test using a module-scoped fixture of its module,
    joins one xdist group: loadgroup keeps a group on one process, so the fixture is made
    once (a module's tests spread over both processes made it once in each, and again
    whenever another module's test came between two of them), and it sends the groups out
    first, the single tests after them filling in to the end. The modules of long tests
    come first, each kept whole (its module fixtures made once in a serial run too)."""
    for item in items:
        group = _xdist_group(item)
        if group is not None:
            item.add_marker(pytest.mark.xdist_group(group))
    modules: dict = {}
    for item in items:
        modules.setdefault(item.path, []).append(item)
    ordered = sorted(modules.values(), key=lambda module: not _long(module))
    items[:] = [item for module in ordered for item in module]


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


#: A tuning study of the PD's kp (tests/test_tune.py's, on a budget of 2 trials).
TUNED_PD = """
name = "pd only"
controllers = ["pd"]
budget = 2
seed = 3
batch = 3
quick = true

[gains.pd.kp]
low = 10.0
high = 400.0
scale = "log"
"""


@dataclasses.dataclass(frozen=True)
class TunedReproduction:
    """A quick ``reproduce`` of the PD with a changed gain and a tuning study beside it."""

    tuned: Path     #: the tuning study's output folder (tune.json)
    out: Path       #: the reproduction's output folder


@pytest.fixture(scope="session")
def tuned_reproduction(tmp_path_factory):
    """``tune`` of TUNED_PD, then ``reproduce --quick --controllers pd --gain pd:kp=60
    --tuned`` of it, in this process (about 12 s), shared by the test of a changed gain in
    the report and that of the tuned report's fair comparison: each reads its own section."""
    from scara_cosim.app.cli import main

    root = tmp_path_factory.mktemp("tuned")
    spec, tuned, out = root / "spec.toml", root / "tuned", root / "rep"
    spec.write_text(TUNED_PD)
    assert main(["tune", str(spec), "--out", str(tuned), "--quiet", "--workers", "1"]) == 0
    assert main(["reproduce", "--quick", "--quiet", "--controllers", "pd", "--gain",
                 "pd:kp=60", "--workers", "1", "--out", str(out), "--tuned", str(tuned)]) == 0
    return TunedReproduction(tuned, out)


@dataclasses.dataclass(frozen=True)
class ForeignReproduction:
    """A quick ``reproduce`` of the PD beside controllers that are not the registry's."""

    out: Path       #: its output folder
    own: str        #: a law of one's own by import path, found through PYTHONPATH only
    fmu: str        #: a PD controller FMU with direct feedthrough
    delayed: Path   #: a PD controller FMU without it (a one-step delay)


@pytest.fixture(scope="session")
def foreign_reproduction(tmp_path_factory, controller_fmus):
    """One quick ``reproduce --controllers pd,OWN,FMU,DELAYED --tol 20`` in a fresh process
    run from elsewhere (about 25 s), shared by the tests of an own controller and of
    controller FMUs beside the PD: each compares its controller with the PD of this run."""
    own = "tests.support.custom_controller_example:JointPD"
    fmu, delayed = str(controller_fmus("feedthrough")), controller_fmus("delayed")
    out, cwd = tmp_path_factory.mktemp("foreign") / "out", tmp_path_factory.mktemp("elsewhere")
    env = dict(os.environ, MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run([sys.executable, "-m", "scara_cosim.app.cli", "reproduce", "--quick",
                           "--out", str(out), "--controllers", f"pd,{own},{fmu},{delayed}",
                           "--tol", "20", "--quiet"], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return ForeignReproduction(out, own, fmu, delayed)


@pytest.fixture
def dask_cluster(tmp_path):
    """A Dask cluster on localhost as a user starts one: ``dask scheduler`` and two ``dask
    worker`` processes; the connected client."""
    with local_dask_cluster(tmp_path) as client:
        yield client
