"""The rules kept by standard tools: ruff's lint and hygiene, import-linter's layer contract (a planted break fails)."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tools import lint_imports as li

ROOT = Path(__file__).resolve().parent.parent
LINTED = ("scara_cosim", "analysis", "tests", "benchmarks", "tools", "examples")


def _ruff(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache",
                           "--config", str(ROOT / "pyproject.toml"), *args],
                          cwd=cwd, capture_output=True, text=True, timeout=120)


def test_ruff_finds_nothing():
    # a recipe's copy of the project (tests/test_recipes.py) has no benchmarks/
    done = _ruff(*(name for name in LINTED if (ROOT / name).is_dir()))
    assert done.returncode == 0, done.stdout + done.stderr


def test_ruff_finds_what_the_suite_once_checked_by_hand(tmp_path):
    """A test defined twice (the first never runs), a raises that passes on any error,
    a module without its docstring, a summary not on the docstring's first line."""
    (tmp_path / "test_a.py").write_text(
        '"""Tests."""\n\nimport pytest\n\n\ndef test_x():\n    pass\n\n\ndef test_x():\n'
        "    with pytest.raises(Exception):\n        pass\n")
    (tmp_path / "bare.py").write_text("import os\n\nprint(os.sep)\n")
    (tmp_path / "late.py").write_text('"""\nThe summary on the second line.\n\nMore.\n"""\n')
    done = _ruff("--output-format", "concise", ".", cwd=tmp_path)
    codes = sorted(line.split()[1] for line in done.stdout.splitlines() if ".py:" in line)
    assert codes == ["B017", "D100", "D212", "F811"], done.stdout


def test_the_layer_contract_is_kept():
    done = li.lint_imports(ROOT)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "2 kept, 0 broken" in done.stdout


def _copy(tmp_path: Path) -> Path:
    for name in ("scara_cosim", "analysis"):
        shutil.copytree(ROOT / name, tmp_path / name,
                        ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy2(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    return tmp_path


def _inject(path: Path, code: str) -> None:
    path.write_text(path.read_text(encoding="utf-8") + f"\n\ndef _injected():\n    {code}\n",
                    encoding="utf-8")


@pytest.mark.parametrize("path, code, expected", [
    # the study calling into the analysis, as the study specs once did (lazily, in a function)
    ("scara_cosim/study/specs.py", "from scara_cosim.analysis.linear.surface import analyse_surface",
     "scara_cosim.study.specs -> scara_cosim.analysis.linear.surface"),
    # the analysis, laid out from its own folder, is seen: it may not call the CLI
    ("analysis/linear/surface.py", "import scara_cosim.app.cli",
     "scara_cosim.analysis.linear.surface -> scara_cosim.app.cli"),
    ("scara_cosim/model/trajectory.py", "from .. import sim",
     "scara_cosim.model.trajectory -> scara_cosim.sim"),
    # control and fmi are siblings that stay independent
    ("scara_cosim/control/base.py", "from scara_cosim.fmi import build",
     "scara_cosim.control.base -> scara_cosim.fmi.build"),
    ("scara_cosim/sim/master.py", "import fmpy",
     "scara_cosim.sim.master -> fmpy"),
])
def test_an_injected_import_breaks_the_contract(tmp_path, path, code, expected):
    root = _copy(tmp_path)
    _inject(root / path, code)
    done = li.lint_imports(root)
    assert done.returncode == 1, done.stdout + done.stderr
    assert "1 kept, 1 broken" in done.stdout and expected in done.stdout, done.stdout


def test_the_contract_names_the_layers_of_the_import_graph():
    """pyproject.toml's layers contract is tools/import_graph.py's LAYERS, top first."""
    import tomllib

    from tools import import_graph as ig

    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    layers = next(c["layers"] for c in config["tool"]["importlinter"]["contracts"]
                  if c["type"] == "layers")
    # the root package is the one module above every layer, and no module imports it
    assert ig.LAYERS[0] == ("=scara_cosim",)
    assert layers == [" | ".join(c.lstrip("=") for c in layer) for layer in ig.LAYERS[1:]]
