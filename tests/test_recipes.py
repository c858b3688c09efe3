"""docs/architecture.md's "how to add" recipes, each followed step by step on a throwaway copy of the project."""

import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
from fnmatch import fnmatch
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
COPIED = ("scara_cosim", "analysis", "docs", "tests", "tools", "fmu_src", "pyproject.toml", "README.md")
#: The checks of the docs and of the layers a recipe must keep green, run in the copy.
CONTRACT_TESTS = ("tests/test_docs_facts.py", "tests/test_docs_api.py", "tests/test_docs_cli.py",
                  "tests/test_faces.py", "tests/test_architecture.py", "tests/test_lint.py")

pytestmark = pytest.mark.slow


@pytest.fixture
def copy(tmp_path):
    """The project's sources in tmp_path/project, without builds or caches."""
    root = tmp_path / "project"
    root.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "build", "fmus")
    for name in COPIED:
        source = ROOT / name
        if source.is_dir():
            shutil.copytree(source, root / name, ignore=ignore)
        else:
            shutil.copy2(source, root / name)
    # installed as scara_cosim.analysis (setup.py's package_dir): the link stands in for the
    # editable install's finder, which knows the checkout's folder, not the copy's
    (root / "scara_cosim" / "analysis").symlink_to(root / "analysis", target_is_directory=True)
    return root


def _run(copy: Path, *args: str, fmu: Path | None = None, check: bool = True,
         timeout: float = 300) -> subprocess.CompletedProcess:
    """``python ARGS`` in the copy, which shadows the checkout on the import path."""
    env = {k: v for k, v in os.environ.items() if k not in ("SCARA_COSIM_FMU", "PYTHONPATH")}
    env["PYTHONPATH"] = str(copy)
    if fmu is not None:
        env["SCARA_COSIM_FMU"] = str(fmu)
    done = subprocess.run([sys.executable, *args], cwd=copy, env=env, capture_output=True,
                          text=True, timeout=timeout)
    if check:
        assert done.returncode == 0, f"{args}: {done.stdout}\n{done.stderr}"
    return done


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text(encoding="utf-8")
    assert text.count(old) == 1, f"{path} no longer has {old!r} once"
    path.write_text(text.replace(old, new), encoding="utf-8")


def test_the_copy_is_what_runs(copy):
    out = _run(copy, "-c", "import scara_cosim, scara_cosim.analysis as a, scara_cosim.analysis.linear.surface as s; "
                           "print(scara_cosim.__file__); print(a.__file__); "
                           "print(s.__file__)").stdout.split()
    assert all(Path(p).is_relative_to(copy) for p in out), out


SOFT_PD = '''

class SoftPD(PD):
    """PD with a quarter of the paper's stiffness (the recipe's example)."""

    name = "pd-soft"
    label = "PD, soft gains"

    def __init__(self, kp: float | Sequence[float] = 10.0,
                 kv: float | Sequence[float] = 5.0) -> None:
        super().__init__(kp, kv)
'''


def test_recipe_a_controller(copy, fmu_path):
    control = copy / "scara_cosim" / "control"
    # 1. its class, in its module's __all__
    with open(control / "joint_space.py", "a", encoding="utf-8") as module:
        module.write(SOFT_PD)
    _edit(control / "joint_space.py", "__all__ = [", '__all__ = ["SoftPD", ')
    # 2. one registry entry
    _edit(control / "registry.py", "from .joint_space import PD,",
          "from .joint_space import PD, SoftPD,")
    _edit(control / "registry.py", "TaskSpaceSlidingMode)", "TaskSpaceSlidingMode, SoftPD)")
    stale = _run(copy, "tools/docs_facts.py", check=False)
    assert stale.returncode == 1
    for region in ("controllers", "registry-names", "study-keys"):
        assert f"region {region!r} is stale" in stale.stderr, stale.stderr
    # 3. the docs written from the registry
    _run(copy, "tools/docs_facts.py", "--write")
    assert "| `pd-soft` | `SoftPD` | `kp`, `kv` |" in (copy / "docs" / "api.md").read_text()
    # every list reads the one entry: the CLI, the study, the analysis, the compiled loop
    result = copy / "run.json"
    _run(copy, "-m", "scara_cosim.app.cli", "run", "--controller", "pd-soft", "--t-end", "0.05",
         "--quiet", "--json", str(result), fmu=fmu_path)
    run = json.loads(result.read_text())
    assert (run["controller"], run["status"]) == ("pd-soft", "ok")
    probe = ("from scara_cosim.study.specs import study_labels\n"
             "from scara_cosim.study.experiments import ALL_CONTROLLERS\n"
             "from scara_cosim.analysis.linear import ANALYSED_CONTROLLERS\n"
             "from scara_cosim.control import make_controller\n"
             "from scara_cosim.sim import simulate\n"
             "print(study_labels()['pd-soft']); print('pd-soft' in ALL_CONTROLLERS)\n"
             "print('pd-soft' in ANALYSED_CONTROLLERS)\n"
             "print(simulate(make_controller('pd-soft'), 0.01, stepper='compiled').stepper)\n")
    lines = _run(copy, "-c", probe, fmu=fmu_path).stdout.splitlines()
    assert lines == ["PD, soft gains (not the paper's)", "True", "True", "compiled"]
    # 4. the tests of the docs and the layers (the recipe leaves the faces' lists as they
    # are, so jedi and mypy over them would only repeat the suite's own run, some 20 s)
    _run(copy, "-m", "pytest", "-q", "-p", "no:cacheprovider", *CONTRACT_TESTS, "-k",
         "not test_jedi_follows_every_name and not test_mypy_passes", fmu=fmu_path)


TOOL_MASS = '''
[[variable]]
name = "tool_mass"
causality = "parameter"
variability = "fixed"
unit = "kg"
start = 0.0
min = 0.0
description = "Mass of a tool at the end effector (the recipe's example; no physics reads it)"
'''


def test_recipe_a_plant_parameter(copy):
    from fmpy import read_model_description

    # 1. the variable, after the others (step 2, the physics, is the user's own)
    with open(copy / "scara_cosim" / "plant_variables.toml", "a", encoding="utf-8") as toml:
        toml.write(TOOL_MASS)
    # 3. the FMUs rebuilt from the copy's sources, the docs' table written
    _run(copy, "-m", "scara_cosim.fmi.build", "--quiet", timeout=600)
    assert "region 'variables' is stale" in _run(copy, "tools/docs_facts.py",
                                                  check=False).stderr
    _run(copy, "tools/docs_facts.py", "--write")
    assert "`tool_mass`" in (copy / "docs" / "fmu.md").read_text()
    n = len(tomllib.loads((ROOT / "scara_cosim" / "plant_variables.toml").read_text())["variable"])
    for fmu in ("ScaraSR800.fmu", "ScaraSR800_fmi3.fmu"):
        md = read_model_description(str(copy / "build" / fmu))
        var = next(v for v in md.modelVariables if v.name == "tool_mass")
        assert (var.causality, var.valueReference, float(var.start)) == ("parameter", n, 0.0)
    # the plant model, the check and the CLI read it
    probe = ("from scara_cosim.model.parameters import nominal_parameters, check_parameter\n"
             "print(nominal_parameters().tool_mass); print(check_parameter('tool_mass', 0.5))")
    assert _run(copy, "-c", probe).stdout.split() == ["0.0", "0.5"]
    _run(copy, "-m", "scara_cosim.app.cli", "run", "--controller", "pd", "--t-end", "0.05",
         "--quiet", "--plant", "tool_mass=0.5")
    refused = _run(copy, "-m", "scara_cosim.app.cli", "run", "--controller", "pd", "--t-end",
                   "0.05", "--quiet", "--plant", "tool_mass=-1", check=False)
    assert refused.returncode == 2 and "tool_mass" in refused.stderr and "-1" in refused.stderr
    # 4. the tests of the docs (test_docs_facts.py checks the variable table's region)
    _run(copy, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/test_docs_facts.py")


SMALL_STUDY = '''# A recipe's example: PD and ID on plants with an uncertain friction level.
name = "friction level"
controllers = ["pd", "id"]
samples = 4
seed = 3
t_end = 1.0

[quick]
samples = 2
t_end = 0.2

[success]
max_error = 0.1

[uncertain.fc1]
distribution = "uniform"
low = 0.5
high = 1.5
'''


def test_recipe_a_study(copy, fmu_path):
    # 1. the spec, among the shipped studies
    spec = copy / "scara_cosim" / "studies" / "friction_level.toml"
    spec.write_text(SMALL_STUDY, encoding="utf-8")
    shipped = tomllib.loads((copy / "pyproject.toml").read_text())["tool"]["setuptools"][
        "package-data"]["scara_cosim"]
    assert any(fnmatch("studies/friction_level.toml", pattern) for pattern in shipped)
    found = _run(copy, "-c", "from scara_cosim.sweep import STUDIES_DIR; "
                             "print(sorted(p.name for p in STUDIES_DIR.glob('*.toml')))").stdout
    assert "friction_level.toml" in found
    # 2. run it
    _run(copy, "-m", "scara_cosim.app.cli", "sweep", "run",
         "scara_cosim/studies/friction_level.toml", "--quick", "--out", "X", "--workers", "1",
         "--quiet", fmu=fmu_path)
    summary = json.loads((copy / "X" / "summary.json").read_text())
    assert ([c["key"] for c in summary["controllers"]], summary["runs"]) == (["pd", "id"], 4)


SECTION = '''

def _colophon(data: Mapping, folder: Path) -> list:
    """How many controllers this report covers (the recipe's example)."""
    return [Heading("Colophon"), Text(f"This report covers {len(data['table1'])} controllers.")]
'''


def test_recipe_a_report_section(copy):
    page = copy / "scara_cosim" / "app" / "report_page" / "sections.py"
    # 1. the section, reading only the report's data
    _edit(page, "\n\ndef build_report(", SECTION + "\n\ndef build_report(")
    # 2. in build_report, in the page's order
    _edit(page, "+ _files(data))", "+ _colophon(data, folder) + _files(data))")
    before = _run(copy, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/test_docs.py",
                  "-k", "results_page_is_what_the_generator_writes", check=False)
    assert before.returncode == 1
    # 3. the results page rendered again from the stored run
    assert "rewrote docs/results.md" in _run(copy, "tools/docs_facts.py", "--write").stdout
    results = (copy / "docs" / "results.md").read_text()
    stored = json.loads((copy / "docs" / "results.json").read_text())
    assert f"## Colophon\n\nThis report covers {len(stored['table1'])} controllers." in results
    html = _run(copy, "-c", "import json, sys\n"
                            "from scara_cosim.app.report_page.sections import build_report\n"
                            "from scara_cosim.report import Figure, to_html\n"
                            "data = json.load(open('docs/results.json'))\n"
                            "blocks = [b for b in build_report(data)\n"
                            "          if not isinstance(b, Figure)]\n"
                            "sys.stdout.write(to_html(blocks, 'r'))").stdout  # no run, no figures
    anchor = re.search(r'<h2 id="([^"]+)">Colophon</h2>', html)
    assert anchor and f'href="#{anchor.group(1)}">Colophon</a>' in html
    # 4. the tests of the results page
    _run(copy, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/test_docs.py",
         "-k", "results_page")
