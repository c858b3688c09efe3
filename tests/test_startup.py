"""Start-up of the command line: each sub-command imports what it runs, and `--help` nothing heavy."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

__all__ = []

ROOT = Path(__file__).resolve().parent.parent

#: Libraries and project packages a single run never uses (together about 1.5 s of
#: imports when they came in with the CLI module).
NOT_FOR_A_RUN = ("dask", "distributed", "pandas", "pyarrow", "matplotlib", "scipy.integrate",
                 "scipy.optimize", "control", "scara_cosim.analysis.forensics", "scara_cosim.analysis.poles.survey",
                 "scara_cosim.report", "scara_cosim.sweep.store", "numba")

# A fresh interpreter per case: this test process has long imported all of them.
_WRAPPER = """
import json, sys
from scara_cosim.app.cli import main
try:
    code = main(sys.argv[2:])
except SystemExit as exc:
    code = exc.code
with open(sys.argv[1], "w") as out:
    json.dump({"code": code, "modules": sorted(sys.modules)}, out)
"""


def _modules_after(argv, tmp_path) -> set[str]:
    report = tmp_path / "modules.json"
    done = subprocess.run([sys.executable, "-c", _WRAPPER, str(report), *argv], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    data = json.loads(report.read_text())
    assert data["code"] == 0, done.stderr
    return set(data["modules"])


def _heavy(modules: set[str]) -> list[str]:
    return sorted(m for m in modules
                  if any(m == h or m.startswith(h + ".") for h in NOT_FOR_A_RUN))


@pytest.mark.parametrize("argv", [
    ["--help"],
    ["run", "--help"],
    ["run", "--controller", "pd", "--t-end", "0.01", "--quiet"],
], ids=["help", "run-help", "run"])
def test_the_command_line_imports_only_what_it_runs(argv, tmp_path, fmu_path):
    assert _heavy(_modules_after(argv, tmp_path)) == []


def test_the_forensics_parser_names_the_forensics_rows():
    """The parser takes the rows' names from the paper so as not to import the forensics."""
    from scara_cosim.analysis.forensics.catalogue import ROWS
    from scara_cosim.study.paper import PAPER_CONTROLLERS

    assert tuple(ROWS) == PAPER_CONTROLLERS


def test_the_engine_face_loads_the_worker_plugin_only_when_named():
    """PlantPlugin subclasses distributed's WorkerPlugin: a worker's context must not load it."""
    done = subprocess.run([sys.executable, "-c",
                           "import sys; from scara_cosim.engine import WorkerContext; "
                           "print('distributed' in sys.modules); "
                           "from scara_cosim.engine import PlantPlugin; "
                           "from scara_cosim.engine.plugin import PlantPlugin as home; "
                           "print(PlantPlugin is home)"],
                          cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert done.stdout.split() == ["False", "True"], done.stderr


def test_run_checks_its_plant_values_without_the_sweep_package(tmp_path, fmu_path):
    """The check of ``--plant NAME=VALUE`` is the plant model's, not the sweep spec's."""
    argv = ["run", "--controller", "pd", "--t-end", "0.01", "--quiet", "--plant", "fc1=1.0"]
    assert not any(m.startswith("scara_cosim.sweep") for m in _modules_after(argv, tmp_path))
