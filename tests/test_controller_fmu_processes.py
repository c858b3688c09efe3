"""Every kind of controller FMU through both loops as a user runs it: `scara-cosim run` in a process of its own, its exit code, stderr and JSON."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from support.controller_fmus import exported_controller_fmu, moved_binaries

ROOT = Path(__file__).resolve().parents[1]
T_END = 0.3
# Every field a run result that ended well has (docs/result-files.md#run-result).
FIELDS = {"controller", "t_end", "dt", "status", "fp", "t_perturb", "duration", "ise", "itse",
          "iae", "itae", "peak", "rms", "peak_norm", "effort", "torque_tv", "wall_time", "loop",
          "coupling", "gains", "plant"}
KINDS = ("c-fmi2", "c-fmi3", "exported-pd", "exported-smcd")


@pytest.fixture(scope="module")
def fmus(controller_fmus, tmp_path_factory):
    """Each kind of controller FMU by name: the C PD of FMI 2.0 and 3.0, and two study
    controllers exported with pythonfmu."""
    folder = tmp_path_factory.mktemp("exported")
    return {"c-fmi2": controller_fmus("feedthrough", 2), "c-fmi3": controller_fmus("feedthrough", 3),
            "exported-pd": exported_controller_fmu(folder, "pd"),
            "exported-smcd": exported_controller_fmu(folder, "smcd")}


def run_cli(args, cwd) -> subprocess.CompletedProcess:
    """``scara-cosim ARGS`` as a process of its own, importing this tree."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "scara_cosim.app.cli", *args], cwd=cwd,
                          env=env, capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("kind", KINDS)
def test_each_kind_runs_in_both_loops_exits_0_says_nothing_on_stderr(fmus, kind, tmp_path):
    results = {}
    for loop in ("python", "compiled"):
        out = tmp_path / f"{loop}.json"
        proc = run_cli(["run", "--controller", str(fmus[kind]), "--t-end", str(T_END),
                        "--stepper", loop, "--quiet", "--json", str(out)], tmp_path)
        # exit 134 here was glibc's abort at exit: a pythonfmu library's destructor wrote
        # into a freed block (scara_cosim/fmi/library.py, _release_python_state_at_exit)
        assert (proc.returncode, proc.stderr) == (0, ""), (loop, proc.returncode, proc.stderr)
        lines = proc.stdout.splitlines()
        assert lines[0] == f"{fmus[kind]}: ok" and lines[2].split()[0] == "ISE"
        assert lines[-1] == f"wrote {out}"
        result = json.loads(out.read_text())
        assert set(result) == FIELDS
        assert (result["status"], result["loop"], result["t_end"], result["duration"]) == (
            "ok", loop, T_END, T_END)
        assert all(math.isfinite(v) for v in (*result["ise"].values(), *result["itse"].values()))
        results[loop] = result
    # the two loops make the same steps (docs/cli.md: the same numbers bit for bit)
    for index in ("ise", "itse", "effort", "peak_norm"):
        assert results["python"][index] == results["compiled"][index], index


@pytest.mark.parametrize("fmi_version, there, here", [
    (2, "win64", "linux64/PDController_feedthrough_fmi2.so"),
    (3, "aarch64-darwin", "x86_64-linux/PDController_feedthrough_fmi3.so")])
def test_one_without_a_binary_for_this_platform_is_refused_before_any_run(
        controller_fmus, tmp_path, fmi_version, there, here):
    fmu = moved_binaries(controller_fmus("feedthrough", fmi_version), tmp_path, there)
    proc = run_cli(["run", "--controller", str(fmu), "--t-end", str(T_END)], tmp_path)
    expected = (f"error: controller FMU {fmu}: it has no binary for this platform "
                f"(binaries/{here}); its binaries are for {there} (docs/controller-fmus.md)")
    assert proc.returncode == 2
    assert proc.stderr.splitlines()[-1].endswith(expected), proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stdout == ""  # no run, no result line
