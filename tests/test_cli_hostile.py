"""The class, not the cases: hostile argument vectors for every sub-command end in 0, 1, 2 or 130, no traceback, at most three lines on stderr."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings

from support.hostile_cli import EXIT_CODES, Places, commands, hostile_case, run_case

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
#: In-process cases per suite run (some 20 ms each); the benchmark tries thousands.
SUITE_CASES = 400
SUBPROCESS_CASES = 8


@pytest.fixture(scope="module")
def places(tmp_path_factory):
    return Places(tmp_path_factory.mktemp("hostile"))


def test_every_sub_command_is_searched():
    """The vectors come from build_parser() itself: a new sub-command is searched too."""
    assert {" ".join(w) for w in commands()} >= {
        "run", "experiment", "robustness", "analyse", "reproduce", "sweep run", "tune",
        "forensics", "fmu-path", "export controller", "export ssp"}


def test_hostile_vectors_in_process_keep_the_rule(places):
    tried = []

    @settings(max_examples=SUITE_CASES, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(hostile_case(places))
    def case(drawn):
        argv, env = drawn
        verdict = run_case(argv, env, places.root)
        tried.append(verdict)
        assert verdict.problem() is None, (argv, env, verdict.problem())

    case()
    assert len(tried) >= SUITE_CASES
    assert {v.code for v in tried} >= {0, 2}  # some passed every check, some were refused


def test_hostile_vectors_from_the_shell_keep_the_rule(places):
    """The real exit path: a process of its own per case (support.hostile_cli's __main__,
    the same guards), its exit code and stderr as the shell sees them."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(TESTS)])}
    cases = []

    @settings(max_examples=SUBPROCESS_CASES, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(hostile_case(places))
    def collect(drawn):
        cases.append(drawn)

    collect()
    for argv, fmu in cases[:SUBPROCESS_CASES]:
        case_env = dict(env)
        case_env.pop("SCARA_COSIM_FMU", None)
        if fmu is not None:
            case_env["SCARA_COSIM_FMU"] = fmu
        done = subprocess.run([sys.executable, "-m", "support.hostile_cli", *argv],
                              capture_output=True, text=True, cwd=places.root, env=case_env,
                              timeout=60)
        lines = done.stderr.splitlines()
        assert done.returncode in EXIT_CODES, (argv, done.stderr)
        assert "Traceback" not in done.stderr and len(lines) <= 3, (argv, lines)
