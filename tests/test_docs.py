"""The documentation stays true: generated tables are current and code examples run."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _python_blocks(path):
    return re.findall(r"```python\n(.*?)```", path.read_text(), re.S)


_DOC_PAGES = sorted((ROOT / "docs").glob("*.md"))


@pytest.mark.parametrize("page", [p for p in _DOC_PAGES if _python_blocks(p)],
                         ids=lambda p: p.name)
def test_doc_page_examples_run(page, tmp_path):
    """All ```python blocks of a page run in order as one script (later ones use earlier names)."""
    parts = [f"# --- docs/{page.name}, python block {i + 1} ---\n{block}"
             for i, block in enumerate(_python_blocks(page))]
    script = tmp_path / f"{page.stem}_examples.py"
    script.write_text("\n".join(parts))
    env = dict(os.environ, MPLBACKEND="Agg")
    try:
        proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                              cwd=tmp_path, timeout=120, env=env)
    except subprocess.TimeoutExpired:
        pytest.fail(f"the examples of docs/{page.name} ran longer than 120 s")
    assert proc.returncode == 0, (
        f"the examples of docs/{page.name} failed (script {script}):\n{proc.stderr}")


def _stored_results():
    return json.loads((ROOT / "docs" / "results.json").read_text(encoding="utf-8"))


def test_results_page_is_what_the_generator_writes_from_the_stored_run():
    """docs/results.md, regenerated from the data the same `reproduce --docs` run stored
    beside it (docs/results.json), is the page: no hand edit, no stale wording or label."""
    from scara_cosim.app.report_page.sections import docs_page

    page = (ROOT / "docs" / "results.md").read_text(encoding="utf-8").splitlines()
    regenerated = docs_page(_stored_results()).splitlines()
    for i, (ours, stored) in enumerate(zip(page, regenerated)):
        assert ours == stored, f"docs/results.md line {i + 1} is not what the generator writes"
    assert len(page) == len(regenerated)


def test_stored_run_is_of_todays_study():
    """What the code fixes cheaply (lengths, criterion, gains, labels, ceiling, surface) is
    what the stored full run used; else the page must be regenerated."""
    from scara_cosim.analysis.settings import DIFFERENCE_STEP, FULL_SIZES, RICHARDSON
    from scara_cosim.analysis.linear.surface import analyse_surface, surface_gains
    from scara_cosim.model.dynamics import fp_ceiling
    from scara_cosim.study.experiments import EXPERIMENTS, TOLERATED_ERROR
    from scara_cosim.study.paper import PAPER_FP_TOLERATED
    from scara_cosim.study.robustness import FP_SEARCH_TOL
    from scara_cosim.study.specs import study_specs

    data = _stored_results()
    assert data["quick"] is False
    specs = study_specs()
    assert [s["key"] for s in data["specs"]] == [s.key for s in specs]
    for stored, spec in zip(data["specs"], specs):
        assert stored["label"] == spec.label and stored["paper"] == spec.paper
        assert stored["gains"] == {k: list(v) for k, v in spec.build().gains().items()}
    assert {r["t_end"] for r in data["table1"].values()} == {EXPERIMENTS[1].t_end}
    assert {(r["t_end"], r["t_perturb"]) for r in data["experiment2"].values()} == {
        (EXPERIMENTS[2].t_end, EXPERIMENTS[2].t_perturb)}
    for key, search in data["searches"].items():
        assert search["tolerated_error"] == TOLERATED_ERROR and search["tol"] == FP_SEARCH_TOL
        assert search["global_ceiling"] == fp_ceiling()
        assert search["paper_fp"] == PAPER_FP_TOLERATED.get(key)
    analysis = data["analysis"]
    assert analysis["fp_ceiling"] == fp_ceiling()
    assert analysis["settings"] == {"quick": False, **FULL_SIZES,
                                    "eps": DIFFERENCE_STEP, "richardson": RICHARDSON}
    paper_smcd, designed = (s.build() for s in study_specs(["smcd", "smcd-designed"]))
    assert analysis["surface"] == {
        "paper": json.loads(json.dumps(analyse_surface(**surface_gains(paper_smcd)).to_dict())),
        "designed": json.loads(json.dumps(analyse_surface(**surface_gains(designed)).to_dict()))}


def _rooms_picture() -> list[Path]:
    """The paths of docs/architecture.md's tree of rooms: each line's names, resolved by the
    line's indentation, and the modules its description names (in the folder it draws)."""
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    block = re.search(r"## Rooms\n.*?```text\n(.*?)```", text, re.S).group(1)
    paths, stack = [], []  # stack: (indent, folder)
    for line in block.splitlines():
        name_column, _, description = line.strip().partition("  ")
        indent = len(line) - len(line.lstrip())
        names = re.findall(r"[\w/]+(?:\.py|/)", name_column)
        stack = [(i, f) for i, f in stack if i < indent] if names else stack
        parent = stack[-1][1] if stack else ROOT
        paths += [parent / n.rstrip("/") for n in names]
        if names and names[0].endswith("/"):
            stack.append((indent, parent / names[0].rstrip("/")))
        folder = stack[-1][1] if stack else ROOT
        paths += [folder / n for n in re.findall(r"\b\w+\.py\b",
                                                 description if names else line)]
    return paths


def test_the_rooms_picture_is_the_tree():
    """Every path drawn exists, and every package of the app and the analysis is drawn."""
    drawn = _rooms_picture()
    assert [p for p in drawn if not p.exists()] == []
    packages = {p.parent for top in ("scara_cosim/app", "analysis")
                for p in (ROOT / top).rglob("__init__.py")}
    assert sorted(packages - set(drawn) - {ROOT / "scara_cosim" / "app"}) == []
