"""The documentation stays true: generated tables are current and code examples run."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_fmu_variable_table_is_current():
    text = (ROOT / "docs" / "fmu.md").read_text()
    table = re.search(r"<!-- variables:begin -->\n(.*?)<!-- variables:end -->", text, re.S)
    assert table, "docs/fmu.md lost its variable-table markers"
    generated = subprocess.run(
        [sys.executable, str(ROOT / "fmu_src" / "generate_sources.py"),
         str(ROOT / "scara_cosim" / "plant_variables.toml"), str(ROOT / "build"), "--markdown"],
        capture_output=True, text=True, check=True).stdout
    assert table.group(1).strip() == generated.strip()


def _python_blocks(path):
    return re.findall(r"```python\n(.*?)```", path.read_text(), re.S)


def test_fmu_doc_examples_run(tmp_path):
    for i, block in enumerate(_python_blocks(ROOT / "docs" / "fmu.md")):
        script = tmp_path / f"example_{i}.py"
        script.write_text(block)
        proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                              cwd=tmp_path, timeout=120)
        assert proc.returncode == 0, proc.stderr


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


def test_results_page_is_generated_by_reproduce():
    """docs/results.md is the text of a full `reproduce --docs` run, never typed by hand."""
    from scara_cosim.app.reproduction_report import GENERATED_MARK

    text = (ROOT / "docs" / "results.md").read_text()
    assert text.startswith(GENERATED_MARK)
    assert "Full runs: experiment 1 lasts 130 s" in text  # not a quick run
    assert "| controller | index | X ours | X paper | X diff |" in text
