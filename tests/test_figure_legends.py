"""No legend over data: every figure the project draws, checked from matplotlib's own boxes as it is written."""

import json
import types
import warnings

import numpy as np

from scara_cosim.report.legends import LegendOverlapWarning, legend_beside, legend_overlaps


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _drawn(draw, *args, **kwargs) -> list[str]:
    """The overlaps save_figure reports while ``draw(*args, **kwargs)`` writes its figure."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", LegendOverlapWarning)
        draw(*args, **kwargs)
    return [str(w.message) for w in caught if issubclass(w.category, LegendOverlapWarning)]


def test_a_point_a_line_and_a_bar_under_a_legend_are_found_and_none_beside_it():
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(4, 3))
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.scatter([0.95], [0.95], label="corner point")           # under "upper right"
    ax.plot([0.05, 0.1], [0.05, 0.1], "o", label="far markers")  # under no legend
    ax.axhline(0.9, label="level")                             # crosses the legend
    ax.bar([0.9], [0.2], width=0.1, bottom=0.75, label="bar")
    ax.legend(loc="upper right")
    fig.canvas.draw()
    found = legend_overlaps(fig)
    assert [p.split(" covers ")[1] for p in found] == [
        'level in the axes ""', 'corner point in the axes ""', 'bar in the axes ""']
    ax.get_legend().remove()
    legend_beside(ax)
    fig.canvas.draw()
    assert legend_overlaps(fig) == []
    plt.close(fig)


def test_save_figure_warns_of_a_legend_over_data(tmp_path):
    from scara_cosim.report import save_figure

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(4, 3))
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.plot([0.95], [0.95], "o", label="top")  # where "upper right" sits
    ax.legend(loc="upper right")
    assert any("covers top" in p for p in _drawn(save_figure, fig, tmp_path / "a.png"))


def _searches(folder):
    """robustness.json's searches as the objects plot_fp_search reads (attributes)."""
    data = json.loads((folder / "robustness.json").read_text(encoding="utf-8"))
    return {key: types.SimpleNamespace(**search) for key, search in data.items()}


def test_the_reproductions_figures_have_their_legends_off_the_data(quick_reproduction,
                                                                   tmp_path):
    from scara_cosim.analysis.forensics.residual_figure import plot_residuals
    from scara_cosim.report.figures import plot_fp_search
    from scara_cosim.report.sweep_figures import plot_ise_ecdf, plot_success

    searches = _searches(quick_reproduction)
    assert {"smcd", "smcd-designed"} <= set(searches)  # the bars the old legend hid
    summary = json.loads((quick_reproduction / "uncertainty" / "summary.json").read_text())
    forensics = json.loads((quick_reproduction / "forensics.json").read_text())
    assert _drawn(plot_fp_search, searches, tmp_path / "fp.png") == []
    assert _drawn(plot_residuals, forensics, tmp_path / "residuals.png") == []
    assert _drawn(plot_success, summary, tmp_path / "success.png") == []
    assert _drawn(plot_ise_ecdf, summary, tmp_path / "ecdf.png") == []


def test_the_run_figures_have_their_legends_off_the_data(fmu_path, tmp_path):
    from scara_cosim.report.figures import plot_errors, plot_tracking
    from scara_cosim.study.experiments import ExperimentRun, run_task

    runs = {k: run_task(ExperimentRun(k, 1.0, fmu=str(fmu_path))) for k in ("pd", "smcd")}
    assert _drawn(plot_tracking, runs, tmp_path / "tracking.png") == []
    assert _drawn(plot_errors, runs, tmp_path / "errors.png", t_perturb=0.5) == []


def test_the_pareto_figure_has_its_legend_off_the_data(tmp_path):
    from scara_cosim.tune.report import plot_pareto

    # tune.json's shape; trials that reach every corner of the frame, as a long study's do
    grid = [(10.0 ** (i / 4), j / 5) for i in range(9) for j in range(6)]
    trials = [{"number": n, "feasible": True, "value": v, "robustness": r}
              for n, (v, r) in enumerate(grid)]
    found = {"trials": trials, "pareto": [t["number"] for t in trials if t["robustness"] == 0],
             "paper": {"value": 3.0, "robustness": 0.5, "gains_from": "paper"}}
    data = {"objective": "ise", "controllers": {"pd": found, "smcd": found}}
    assert _drawn(plot_pareto, data, tmp_path / "pareto.png") == []


def _sampled(i: int) -> types.SimpleNamespace:
    """A sampled loop's result as the sampled figures read it: shapes like the analysis's."""
    grid = np.geomspace(1e-4, 1e-1, 40)
    omega = np.geomspace(0.1, np.pi / 1e-3, 200)
    response = (20.0 + 5 * i) / (1j * omega * (1j * omega / 50.0 + 1.0) ** 2)
    margins = types.SimpleNamespace(gain=(3.0 - 0.1 * i, 4.0), phase=(40.0, 50.0 + i),
                                    disk=0.5 + 0.05 * i)
    return types.SimpleNamespace(
        dt_scan=(grid, 0.95 + grid * (5.0 + i)),
        dt_limit=types.SimpleNamespace(limit=0.01 * (i + 1)),
        joint_loop=types.SimpleNamespace(t=1.0 + i, omega=omega, response=response),
        fp=1.0 + 20.0 * i, at=[types.SimpleNamespace(margins=margins)])


def test_the_analysis_figures_have_their_legends_off_the_data(tmp_path):
    from scara_cosim.analysis.poles.figures import plot_max_real_vs_fp
    from scara_cosim.analysis.sampled.figures import (plot_joint_loop, plot_margins_vs_fp,
                                                      plot_radius_vs_dt)

    names = ("pd", "pdg", "id", "smcd")
    fps = np.linspace(1.0, 180.0, 12)
    sweeps = {n: types.SimpleNamespace(fps=fps, max_real=-5.0 + (i + 1) * fps / 30.0)
              for i, n in enumerate(names)}
    limits = {n: types.SimpleNamespace(fp_limit=30.0 * (i + 1), ceiling=169.56)
              for i, n in enumerate(names)}
    nominal = {n: _sampled(i) for i, n in enumerate(names)}
    fp_sweeps = {n: [_sampled(i), _sampled(i + 1)] for i, n in enumerate(names)}
    assert _drawn(plot_max_real_vs_fp, sweeps, limits, tmp_path / "real.png") == []
    assert _drawn(plot_radius_vs_dt, nominal, 1e-3, tmp_path / "radius.png") == []
    assert _drawn(plot_margins_vs_fp, fp_sweeps, tmp_path / "margins.png") == []
    assert _drawn(plot_joint_loop, nominal, tmp_path / "loop.png") == []
