"""What the commands say on a terminal and in a pipe: tables, progress bars and lines with an ETA, a best trial's command pasted back, --debug on a user's controller."""

import doctest
import json
import os
import pty
import re
import shlex
import subprocess
import sys
import threading
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "scara_cosim.app.cli"]
ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]")

#: Two trials of PD's kp at the quick length: the shortest tune there is.
SPEC = """
name = "two trials"
controllers = ["pd"]
budget = 2
seed = 3
batch = 2
quick = true

[gains.pd.kp]
low = 10.0
high = 400.0
scale = "log"
"""


def _env(**extra) -> dict:
    return {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "120", **extra}


@pytest.mark.parametrize("module", ["scara_cosim.app.cli.tables", "scara_cosim.tune.rerun"])
def test_the_examples_of_the_tables_and_of_the_rerun_line_run(module):
    import importlib

    found = doctest.testmod(importlib.import_module(module))
    assert found.attempted >= 2 and found.failed == 0


def _on_a_terminal(argv, cwd) -> tuple[int, str, str]:
    """``scara-cosim ARGV`` with stderr on a pseudo-terminal (stdout a pipe): its exit
    code, stdout, and what the terminal received."""
    master, slave = pty.openpty()
    proc = subprocess.Popen([*CLI, *argv], cwd=cwd, env=_env(), stdout=subprocess.PIPE,
                            stderr=slave, text=True)
    os.close(slave)
    drawn = bytearray()

    def read() -> None:  # drained as it comes: a full terminal buffer would block the bars
        while True:
            try:
                chunk = os.read(master, 4096)
            except OSError:  # EIO: the last writer closed
                return
            if not chunk:
                return
            drawn.extend(chunk)

    reader = threading.Thread(target=read)
    reader.start()
    out, _ = proc.communicate(timeout=300)
    reader.join(timeout=30)
    os.close(master)
    return proc.returncode, out, drawn.decode("utf-8", "replace")


def test_tune_draws_bars_with_an_eta_and_its_best_command_pasted_reruns_the_trial(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    code, out, drawn = _on_a_terminal(["tune", str(spec), "--out", str(tmp_path / "t"),
                                       "--workers", "1"], tmp_path)
    assert code == 0, drawn
    # a rich bar (its glyphs, redrawn in place) with the trials counted and an ETA
    assert "\x1b[" in drawn and "━" in drawn, drawn
    plain = ANSI.sub("", drawn.replace("\r", "\n"))
    assert re.search(r"tune pd ━+ 2/2 trials, elapsed [^,]+, ETA 0 s", plain), plain
    assert re.search(r"tune: FP searches ━+ 1/2 searches, elapsed [^,]+, ETA \d", plain), plain
    best = json.loads((tmp_path / "t" / "tune.json").read_text())["controllers"]["pd"]["best"]
    [row] = [line.split() for line in out.splitlines() if line.startswith("pd ")]
    [command] = [line.split(": ", 1)[1] for line in out.splitlines()
                 if line.startswith("rerun pd's best: ")]
    # pasted as a user would: the shell's words, the program's name for this interpreter
    words = shlex.split(command)
    assert words[:2] == ["scara-cosim", "run"]
    rerun = tmp_path / "rerun.json"
    done = subprocess.run([*CLI, *words[1:], "--json", str(rerun)], cwd=tmp_path, env=_env(),
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    ise = json.loads(rerun.read_text())["ise"]
    assert ise["x"] + ise["y"] == best["value"]  # the trial's run, to the last digit
    assert row[2] == format(best["value"], "#.4g")  # and the figure tune printed
    # stderr a pipe: plain progress lines, each with its ETA, no bar and no rewriting
    lines = done.stderr.splitlines()
    assert lines and "\r" not in done.stderr and "\x1b[" not in done.stderr
    assert all(re.fullmatch(r"run pd: \d+/13000 steps \(\d+ %\), .*, ETA (-|\d.*s)", line)
               for line in lines), lines
    assert lines[-1].startswith("run pd: 13000/13000 steps (100 %)")


#: A user's controller whose torque raises on its fifth call.
BOOM = '''"""A controller of a user's own that raises."""

from scara_cosim.control import Controller


class Boom(Controller):
    name = "boom"
    label = "Boom"

    def gains(self):
        return {}

    def torque(self, t, xc, y, r):
        if t >= 0.004:
            raise RuntimeError("boom")
        return (0.0, 0.0)
'''


@pytest.mark.parametrize("debug", [False, True], ids=["one-line", "debug"])
def test_a_users_controller_that_raises_is_named_at_its_line_and_debug_adds_the_traceback(
        tmp_path, debug):
    (tmp_path / "my_ctrl.py").write_text(BOOM)
    line = BOOM.splitlines().index('            raise RuntimeError("boom")') + 1
    argv = [*(["--debug"] if debug else []), "run", "--controller", "my_ctrl:Boom",
            "--t-end", "0.01", "--quiet"]
    done = subprocess.run([*CLI, *argv], cwd=tmp_path, capture_output=True, text=True,
                          timeout=120, env=_env(PYTHONPATH=f"{ROOT}{os.pathsep}{tmp_path}"))
    err = done.stderr.splitlines()
    assert done.returncode == 1 and err, done.stderr
    assert err[-1] == ("scara-cosim: run my_ctrl:Boom: the controller raised RuntimeError: "
                       f"boom at t=0.004 s (my_ctrl.py:{line} in torque)")
    if not debug:
        assert len(err) == 1
        return
    assert err[0] == "Traceback (most recent call last):"
    assert f'  File "{tmp_path / "my_ctrl.py"}", line {line}, in torque' in err
    assert err[-2] == "RuntimeError: boom"
