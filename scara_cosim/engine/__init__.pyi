"""The face of scara_cosim.engine for editors and type checkers; lazy_loader reads its imports."""

from .cluster import Engine as Engine, engine_for as engine_for
from .errors import (ClusterLost as ClusterLost, EngineError as EngineError,
                     TaskFailed as TaskFailed)
from .interrupts import Interrupted as Interrupted
from .plugin import PlantPlugin as PlantPlugin
from .progress import RunProgress as RunProgress
from .worker import (FmuHere as FmuHere, FmuOnWorkers as FmuOnWorkers,
                     WorkerContext as WorkerContext, worker_context as worker_context)

__all__ = ["ClusterLost", "Engine", "EngineError", "FmuHere", "FmuOnWorkers", "Interrupted",
           "PlantPlugin", "RunProgress", "TaskFailed", "WorkerContext", "engine_for",
           "worker_context"]
