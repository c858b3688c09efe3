"""CLI failures end in one line on stderr and a non-zero exit, never a traceback."""

import subprocess
import sys

from scara_cosim.app.cli import main


def test_a_plant_that_cannot_initialise_is_one_line_and_exit_1(capsys):
    # FP = 1e9 from t = 0: M(q) is not positive definite, the FMU refuses to initialise
    code = main(["run", "--controller", "pd", "--fp", "1e9", "--t-end", "1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1
    assert len(err) == 1 and err[0].startswith("scara-cosim: the plant failed: ")
    assert "not positive definite" in err[0] and "FP in force = 1e+09" in err[0]


def test_from_the_shell_it_is_the_same_line_without_a_traceback():
    done = subprocess.run([sys.executable, "-m", "scara_cosim.app.cli", "run", "--controller",
                           "pd", "--fp", "1e9", "--t-end", "1"], capture_output=True, text=True)
    assert done.returncode == 1
    assert "Traceback" not in done.stderr and len(done.stderr.strip().splitlines()) == 1
