"""`run --plot`: the figure's lines are the run's signals, and the command writes the PNG at its size."""

import subprocess
import sys

import numpy as np

from scara_cosim.control import PD
from scara_cosim.report.figure_file import FIGURE_DPI
from scara_cosim.report.run_plot import RUN_PLOT_INCHES, run_figure
from scara_cosim.sim import simulate


def test_each_row_draws_the_runs_own_signals_in_their_units():
    log = simulate(PD(), 0.5, stepper="python").log
    fig = run_figure(log, "pd")
    axes = fig.axes
    assert [ax.get_ylabel() for ax in axes] == ["angle (rad)", "error (rad)", "torque (N·m)"]
    assert axes[-1].get_xlabel() == "time (s)"
    # the joint angles beside their references, then the errors, then the torques
    want = [("q1", "q2", "q1d", "q2d"), ("e1", "e2"), ("tau1", "tau2")]
    for ax, columns in zip(axes, want):
        assert len(ax.lines) == len(columns)
        for line, name in zip(ax.lines, columns):
            np.testing.assert_array_equal(line.get_xdata(), log.t)
            np.testing.assert_array_equal(line.get_ydata(), log.column(name))
            assert np.ptp(line.get_ydata()) > 0  # a run from rest moves every one of them
    # the errors are the references less the angles, as the plant logged them
    np.testing.assert_allclose(log.column("e1"), log.column("q1d") - log.column("q1"))


def test_run_plot_writes_a_png_of_the_size_it_sets(tmp_path):
    from PIL import Image

    png = tmp_path / "pd.png"
    done = subprocess.run([sys.executable, "-m", "scara_cosim.app.cli", "run", "--controller",
                           "pd", "--t-end", "2", "--quiet", "--plot", str(png)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    with Image.open(png) as image:
        assert image.size == (round(RUN_PLOT_INCHES[0] * FIGURE_DPI),
                              round(RUN_PLOT_INCHES[1] * FIGURE_DPI))
        pixels = np.asarray(image.convert("L"))
    # three rows of axes, each with coloured lines: no blank third of the picture
    for third in np.array_split(pixels, 3):
        assert (third < 200).mean() > 0.01
