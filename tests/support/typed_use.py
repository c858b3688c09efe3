"""A typed use of the faces' main entry points, for mypy only (tests/test_faces.py); never run."""

from pathlib import Path

from scara_cosim import load_results
from scara_cosim.analysis import ControllerPoles, SurfaceAnalysis, analyse_surface, controller_poles
from scara_cosim.app.results import Comparison, Results, Run, compare_results
from scara_cosim.control import Controller, make_controller
from scara_cosim.fmi import fmu_path, resolve_fmu
from scara_cosim.model import FlowerTrajectory, PlantParameters, fp_ceiling, nominal_parameters
from scara_cosim.sim import RunResult, simulate
from scara_cosim.study import ControllerSpec, Experiment, experiment, study_specs
from scara_cosim.sweep import SweepSpec, load_spec

__all__ = ["use"]


def use(spec_file: Path) -> None:
    """Each call with the types its signature promises; mypy checks that they agree."""
    params: PlantParameters = nominal_parameters()
    ceiling: float = fp_ceiling(params) + params.FP
    controller: Controller = make_controller("pd", kp=60.0)
    fmu: Path = resolve_fmu(None) if ceiling else fmu_path(build=False)
    result: RunResult = simulate(controller, 0.5, fp=params.FP)
    first: Experiment = experiment(1, quick=True)
    specs: tuple[ControllerSpec, ...] = study_specs(["pd"])
    surface: SurfaceAnalysis = analyse_surface(60.0, 100.0, 10.0)
    poles: ControllerPoles = controller_poles("pd", plant_params=params)
    sweep: SweepSpec = load_spec(spec_file, quick=True)
    results: Results = load_results(spec_file.parent)
    run: Run = results.experiment1["pd"]
    ise: float | None = run.index("ise", "x")
    compared: Comparison = compare_results(results, results)
    print(fmu, result, first, specs, surface, poles, sweep, FlowerTrajectory(), ise, compared)
