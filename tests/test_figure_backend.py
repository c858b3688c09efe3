"""The project's figures leave the user's matplotlib alone: its backend as chosen, no figure in pyplot's manager."""

import importlib.util
import types

import numpy as np
import pytest

#: Every module that draws a figure, run afresh by the test as at a user's first import.
FIGURE_MODULES = ("scara_cosim.report.figure_file", "scara_cosim.report.figures",
                  "scara_cosim.report.sweep_figures", "scara_cosim.tune.report",
                  "scara_cosim.analysis.poles.figures", "scara_cosim.analysis.sampled.figures",
                  "scara_cosim.analysis.forensics.residual_figure")


def _run_afresh(name: str) -> None:
    """Run the module's code again in a copy of it that is not registered: what importing
    it does to matplotlib happens again, and every other module keeps the functions it
    holds (a reloaded module's functions would no longer pickle for the drawing process)."""
    spec = importlib.util.find_spec(name)
    spec.loader.exec_module(importlib.util.module_from_spec(spec))


def _ns(**fields):
    return types.SimpleNamespace(**fields)


def _draw_one_each(folder):
    """One figure from each figure module, from small inputs of the shapes they read;
    the figures the analysis returns, and the paths written."""
    from scara_cosim.analysis.forensics.residual_figure import plot_residuals
    from scara_cosim.analysis.poles.figures import plot_max_real_vs_fp
    from scara_cosim.analysis.sampled.figures import plot_radius_vs_dt
    from scara_cosim.report.figures import plot_fp_search
    from scara_cosim.report.sweep_figures import plot_success
    from scara_cosim.tune.report import plot_pareto

    fps = np.array([1.0, 2.0, 4.0])
    grid = np.array([1e-3, 2e-3, 4e-3])
    hypothesis = {"row": "pd", "name": "as printed", "n_free": 0, "max_abs_rel_error": 0.5,
                  "rel_error": {"ise": {"x": 0.1, "y": -0.2}, "itse": {"x": 0.3, "y": 0.5}}}
    trial = {"number": 0, "feasible": True, "value": 0.02, "robustness": 0.4}
    returned = [
        plot_max_real_vs_fp({"pd": _ns(fps=fps, max_real=[-1.0, -0.5, 0.2])},
                            {"pd": _ns(fp_limit=3.0, ceiling=5.0)}),
        plot_radius_vs_dt({"pd": _ns(dt_scan=(grid, [0.9, 0.95, 1.02]),
                                     dt_limit=_ns(limit=3e-3))}, 1e-3),
    ]
    written = [
        plot_fp_search({"pd": _ns(fp_tolerated=3.5, paper_fp=4.0, global_ceiling=5.0)},
                       folder / "fp.png"),
        plot_success({"name": "s", "controllers": [
            {"label": "PD", "runs": 4, "p_success": 0.5, "wilson95": [0.15, 0.85]}]},
            folder / "success.png"),
        plot_pareto({"objective": "ise", "controllers": {"pd": {
            "trials": [trial], "pareto": [0], "paper": None}}}, folder / "pareto.png"),
        plot_residuals({"rows": {"pd": {"best": "as printed"}}, "hypotheses": [hypothesis]},
                       folder / "residuals.png"),
    ]
    return returned, written


@pytest.fixture
def svg_backend():
    """pyplot on the svg backend (headless, not Agg) for the test, then as it was."""
    import matplotlib.pyplot as plt

    before = plt.get_backend()
    plt.switch_backend("svg")
    yield
    plt.switch_backend(before)


def test_drawing_every_figure_keeps_the_backend_and_registers_no_figure(svg_backend,
                                                                         tmp_path):
    import matplotlib
    import matplotlib.pyplot as plt

    open_before = plt.get_fignums()
    for name in FIGURE_MODULES:
        _run_afresh(name)
    returned, written = _draw_one_each(tmp_path)
    assert (matplotlib.get_backend(), matplotlib.rcParams["backend"]) == ("svg", "svg")
    assert plt.get_fignums() == open_before
    # what the analysis returns without a path still draws (to show or save)
    returned[0].savefig(tmp_path / "returned.png")
    assert [p.read_bytes()[:8] for p in [*written, tmp_path / "returned.png"]] == \
        [b"\x89PNG\r\n\x1a\n"] * 5
