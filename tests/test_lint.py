"""The rules kept by standard tools: ruff's lint and hygiene (a planted finding fails)."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LINTED = ("scara_cosim", "analysis", "tests", "benchmarks", "tools")


def _ruff(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache",
                           "--config", str(ROOT / "pyproject.toml"), *args],
                          cwd=cwd, capture_output=True, text=True, timeout=120)


def test_ruff_finds_nothing():
    done = _ruff(*LINTED)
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
