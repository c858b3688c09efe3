"""Studies whose controllers are all controller FMUs that cannot be linearised run to their end: the analysis leaves them out, says which capability each lacks, and every file and the report are written."""

import json
import os
import subprocess
import sys
from pathlib import Path

from scara_cosim.analysis.poles.survey import NOT_ANALYSED_FMU

ROOT = Path(__file__).resolve().parents[1]


def _command(*argv):
    return subprocess.run([sys.executable, "-m", "scara_cosim.app.cli", *argv],
                          capture_output=True, text=True, timeout=600,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})


#: Why the variant without FMU states (and without directional derivatives) is left out.
WHY = NOT_ANALYSED_FMU.format(missing="no directional derivatives and no canGetAndSetFMUstate")


def _left_out(poles: dict, fmu: str) -> None:
    assert poles["nominal"] == {} and poles["fp_table"] == [] and poles["failed"] == {}
    assert poles["not_analysed"] == {fmu: WHY}


def test_analyse_of_a_controller_fmu_alone_writes_its_files_and_says_why(controller_fmus,
                                                                         tmp_path):
    fmu, out = str(controller_fmus("nostate")), tmp_path / "out"
    done = _command("analyse", "--quick", "--workers", "1", "--controllers", fmu, "--out",
                    str(out))
    assert (done.returncode, done.stderr) == (0, "")
    assert f"left out of the linear analysis: {fmu}: {WHY}" in done.stdout
    _left_out(json.loads((out / "poles.json").read_text()), fmu)
    assert json.loads((out / "sampled.json").read_text())["limit_table"] == []
    text = (out / "analysis.md").read_text()
    assert "left out every controller of this study" in text and WHY in text
    assert not list(out.glob("*.png"))  # no figure of nothing


def test_reproduce_of_a_controller_fmu_alone_writes_the_report(controller_fmus, tmp_path):
    fmu, out = str(controller_fmus("nostate")), tmp_path / "out"
    done = _command("reproduce", "--quick", "--quiet", "--workers", "1", "--controllers", fmu,
                    "--out", str(out))
    assert (done.returncode, done.stderr) == (0, "")
    for name in ("table1.json", "experiment2.json", "robustness.json", "poles.json",
                 "sampled.json", "analysis.md", "report.md", "report.html"):
        assert (out / name).is_file(), name
    _left_out(json.loads((out / "poles.json").read_text()), fmu)
    assert json.loads((out / "robustness.json").read_text())[fmu]["status"] == "ok"
    report = (out / "report.md").read_text()
    assert "left out every controller of this study" in report and WHY in report
