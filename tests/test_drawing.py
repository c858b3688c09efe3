"""The figure drawer: the same PNG bytes drawn in its process or in place, errors named, no figure lost to a killed drawing process."""

import os
import signal
import time

import numpy as np
import pytest

from scara_cosim.report.drawing import Drawer
from scara_cosim.report.figures import plot_errors
from scara_cosim.study.experiments import ExperimentRun, run_task


def _line(path, values, pid_file=None, pause=0.0):
    """A small figure; ``pid_file`` records which process drew it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    time.sleep(pause)
    fig, ax = plt.subplots(figsize=(3, 2))
    ax.plot(values)
    fig.savefig(path, dpi=60)
    plt.close(fig)
    if pid_file is not None:
        pid_file.write_text(str(os.getpid()))


def _fails(path):
    raise ValueError(f"no data for {path.name}")


def _kills_its_process(path, parent: int):
    """Dies when a drawing process runs it; draws when the parent does."""
    if os.getpid() != parent:
        os.kill(os.getpid(), signal.SIGKILL)
    _line(path, [1.0, 2.0])


@pytest.fixture(scope="module")
def results(fmu_path):
    return {k: run_task(ExperimentRun(k, 0.5, fmu=str(fmu_path))) for k in ("pd", "smcd")}


def test_the_drawing_process_writes_the_bytes_drawn_in_place(tmp_path, results):
    with Drawer() as drawer:
        drawer.submit(plot_errors, results, tmp_path / "background.png", "errors",
                      t_perturb=0.25)
    with Drawer(background=False) as drawer:
        drawer.submit(plot_errors, results, tmp_path / "here.png", "errors", t_perturb=0.25)
    assert (tmp_path / "background.png").read_bytes() == (tmp_path / "here.png").read_bytes()


def test_this_process_draws_what_the_drawing_process_has_not_started(tmp_path):
    values = np.linspace(0.0, 1.0, 5)
    with Drawer() as drawer:
        drawer.submit(_line, tmp_path / "slow.png", values, tmp_path / "slow.pid", pause=2.0)
        for i in range(4):
            drawer.submit(_line, tmp_path / f"{i}.png", values, tmp_path / f"{i}.pid")
    pids = {p.stem: int(p.read_text()) for p in tmp_path.glob("*.pid")}
    assert len(pids) == 5 and all((tmp_path / f"{k}.png").exists() for k in pids)
    assert pids["slow"] != os.getpid()
    assert pids["3"] == os.getpid()  # the last one, stolen while the slow one was drawn


def test_a_drawing_error_names_the_figure_and_the_others_are_still_drawn(tmp_path):
    with pytest.raises(ValueError, match="no data for bad.png") as caught:
        with Drawer() as drawer:
            drawer.submit(_line, tmp_path / "before.png", [0.0, 1.0])
            drawer.submit(_fails, tmp_path / "bad.png")
            drawer.submit(_line, tmp_path / "after.png", [0.0, 1.0])
    assert any("_fails" in note for note in caught.value.__notes__)
    assert (tmp_path / "before.png").exists() and (tmp_path / "after.png").exists()


def test_no_figure_is_lost_to_a_killed_drawing_process(tmp_path):
    with Drawer() as drawer:
        drawer.submit(_kills_its_process, tmp_path / "killer.png", os.getpid())
        time.sleep(3.0)  # let it die before the next figures are submitted
        drawer.submit(_line, tmp_path / "next.png", [0.0, 1.0])
    assert (tmp_path / "killer.png").exists() and (tmp_path / "next.png").exists()
