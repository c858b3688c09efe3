"""The one place where the sweep engine reaches into the rest of scara_cosim (repoint here)."""

from __future__ import annotations

from ..control.base import Controller
from ..control.registry import make_controller
from ..engine.cluster import STEP_COST, Engine, EngineError, chunk_size, split
from ..engine.progress import RunProgress
from ..engine.worker import WorkerContext
from ..study.experiments import EXPERIMENTS, TOLERATED_ERROR, ControllerSpec, write_json
from ..fmi.build import resolve_fmu
from ..sim.master import DEFAULT_DIVERGENCE_BOUND, DEFAULT_DT, RunResult, simulate
from ..model.parameters import (ParameterError, Variable, check_parameter, nominal_parameters,
                                parameter_variables, plant_variables)
from ..fmi.co_simulation import Plant
from ..fmi.instance import PlantError, unpacked_fmu
from ..study.specs import apply_gain_changes, study_specs
from ..model.trajectory import FlowerTrajectory, ReferenceTable

__all__ = [
    "STEP_COST", "Engine", "EngineError", "RunProgress", "WorkerContext", "chunk_size",
    "split", "Controller", "ControllerSpec", "DEFAULT_DT", "DEFAULT_DIVERGENCE_BOUND",
    "FlowerTrajectory", "Plant", "PlantError", "ReferenceTable", "RunResult",
    "Variable", "EXPERIMENTS", "TOLERATED_ERROR", "resolve_fmu", "make_controller",
    "plant_variables", "parameter_variables", "check_parameter", "ParameterError",
    "nominal_parameters", "simulate", "study_specs", "apply_gain_changes",
    "unpacked_fmu", "write_json",
]
