"""Every fact once (issue 18.2): what one module defines, the others read (the values compared, not the code's shape)."""

import ast
from pathlib import Path

from scara_cosim.sim.master import DEFAULT_DT

__all__ = []

ROOT = Path(__file__).resolve().parent.parent
SOURCES = ("scara_cosim", "analysis")


def _modules(*packages):
    for package in packages:
        yield from sorted((ROOT / package).rglob("*.py"))


def test_the_forensics_hypotheses_name_the_sample_time_they_run_at():
    from scara_cosim.analysis.forensics.catalogue import row_hypotheses
    from scara_cosim.analysis.forensics.choices import Setting

    printed = f"{DEFAULT_DT * 1e3:g} ms"
    words = [h.description for h in row_hypotheses("pd", Setting())]
    assert any(printed in w for w in words)


def test_the_analysed_controllers_are_the_registrys():
    from scara_cosim.analysis.linear.linearisation import ANALYSED_CONTROLLERS
    from scara_cosim.control.registry import CONTROLLERS

    assert ANALYSED_CONTROLLERS == tuple(CONTROLLERS)


#: Commands whose --controllers picks among what a result folder holds, not the study's.
_FOLDER_CHOICES = {"animate"}


def _controllers_helps(parser):
    import argparse

    for action in parser._actions:
        if "--controllers" in action.option_strings:
            yield action.help
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                if name not in _FOLDER_CHOICES:
                    yield from _controllers_helps(sub)


def test_the_command_line_lists_the_studys_keys(monkeypatch):
    from scara_cosim.app.cli import common, program as cli

    monkeypatch.setattr(common, "study_labels", lambda: {"law-a": "A", "law-b": "B"})
    helps = list(_controllers_helps(cli.build_parser()))
    assert helps and all("law-a, law-b" in h for h in helps)


#: Standard-library modules newer than some Python 3, with the version that brought them.
_STDLIB_SINCE = {"tomllib": (3, 11)}


def test_requires_python_admits_no_interpreter_the_code_cannot_import_on():
    import re
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    floor = tuple(int(v) for v in
                  re.fullmatch(r">=(\d+)\.(\d+)", project["requires-python"]).groups())
    needed = [(since, path.relative_to(ROOT).as_posix())
              for path in _modules(*SOURCES)
              for n in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
              if isinstance(n, (ast.Import, ast.ImportFrom))
              for name in ([a.name for a in n.names] if isinstance(n, ast.Import)
                           else [n.module or ""])
              if (since := _STDLIB_SINCE.get(name.split(".")[0])) and since > floor]
    assert needed == []
    # the requirement says it once: no dependency repeats the floor in a marker
    extras = [d for ds in project.get("optional-dependencies", {}).values() for d in ds]
    assert not [d for d in [*project["dependencies"], *extras] if "python_version" in d]


def test_the_version_is_written_only_in_the_package():
    import tomllib

    import scara_cosim

    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert "version" not in config["project"] and "version" in config["project"]["dynamic"]
    assert config["tool"]["setuptools"]["dynamic"]["version"] == {
        "attr": "scara_cosim.__version__"}
    assert isinstance(scara_cosim.__version__, str) and scara_cosim.__version__


def test_labels_are_shortened_by_the_studys_function():
    from scara_cosim.study.specs import short_label, study_labels

    assert short_label(study_labels()["smcd-task"]) == "SMCD, task space"
    assert short_label("PD") == "PD"


def test_a_figure_is_written_at_the_figure_dpi_and_closed(tmp_path):
    import matplotlib.pyplot as plt
    from PIL import Image

    from scara_cosim.report.figure_file import FIGURE_DPI, save_figure

    fig, ax = plt.subplots(figsize=(2.0, 1.0))
    ax.plot([0.0, 1.0])
    written = save_figure(fig, tmp_path / "f.png")
    assert not plt.fignum_exists(fig.number)
    dpi = Image.open(written).info["dpi"]
    assert round(dpi[0]) == FIGURE_DPI


def test_the_plant_variables_file_names_modules_and_files_that_exist():
    import importlib.util
    import re

    text = (ROOT / "scara_cosim" / "plant_variables.toml").read_text(encoding="utf-8")
    comments = "\n".join(line.partition("#")[2] for line in text.splitlines() if "#" in line)
    modules = re.findall(r"\b(?:scara_cosim|analysis)(?:\.\w+)+", comments)
    files = re.findall(r"[\w/]+\.(?:py|md|c|h)\b", comments)
    assert modules and files
    assert [m for m in modules if importlib.util.find_spec(m) is None] == []
    assert [f for f in files if not (ROOT / f).exists()] == []


def test_the_plant_io_names_are_the_fmus(fmu_path):
    """INPUT/OUTPUT/STATE_NAMES, read from plant_variables.toml, are the built FMU's."""
    from fmpy import read_model_description

    from scara_cosim.model import INPUT_NAMES, OUTPUT_NAMES, STATE_NAMES

    md = read_model_description(str(fmu_path))
    by = {c: tuple(v.name for v in md.modelVariables if v.causality == c)
          for c in ("input", "output")}
    assert (INPUT_NAMES, OUTPUT_NAMES) == (by["input"], by["output"])
    assert STATE_NAMES == tuple(d.variable.derivative.name for d in md.derivatives)
    assert OUTPUT_NAMES[:len(STATE_NAMES)] == STATE_NAMES  # the master's y is outputs[:4]
