"""The one place where the sweep engine reaches into the rest of scara_cosim (repoint here)."""

from __future__ import annotations

from ..controllers import Controller, make_controller
from ..document import Bullets, Figure, Heading, Table, Text, to_html, to_markdown
from ..engine.cluster import STEP_COST, Engine, EngineError, chunk_size, split
from ..engine.progress import RunProgress
from ..engine.worker import WorkerContext, worker_context
from ..experiments import ControllerSpec, write_json
from ..fmu import fmu_path
from ..master import DEFAULT_DT, DEFAULT_ERROR_BOUND, RunResult, simulate
from ..parameters import Variable, nominal_parameters, plant_variables
from ..plant import Plant, PlantError, unpacked_fmu
from ..study import study_specs
from ..trajectory import FlowerTrajectory, ReferenceTable

__all__ = [
    "STEP_COST", "Engine", "EngineError", "RunProgress", "WorkerContext", "chunk_size",
    "split", "worker_context",
    "Bullets", "Controller", "ControllerSpec", "DEFAULT_DT", "DEFAULT_ERROR_BOUND", "Figure",
    "FlowerTrajectory", "Heading", "Plant", "PlantError", "ReferenceTable", "RunResult",
    "Table", "Text", "Variable", "fmu_path", "make_controller", "plant_variables",
    "nominal_parameters", "simulate", "study_specs", "to_html", "to_markdown", "unpacked_fmu", "write_json",
]
