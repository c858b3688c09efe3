"""The face of scara_cosim.fmi for editors and type checkers; lazy_loader reads its imports."""

from .build import (FmuBuildError as FmuBuildError, build_fmu as build_fmu, built_fmu as built_fmu,
                    fmu_path as fmu_path, resolve_fmu as resolve_fmu)
from .co_simulation import Plant as Plant
from .controller_fmu import (ControllerDescription as ControllerDescription,
                             ControllerFmuError as ControllerFmuError,
                             describe_controller_fmu as describe_controller_fmu)
from .coupling import COUPLINGS as COUPLINGS, Coupling as Coupling
from .hybrid import HybridPlant as HybridPlant
from .instance import FmiStatus as FmiStatus, PlantError as PlantError
from .model_exchange import (ModelExchangePlant as ModelExchangePlant,
                             PlantEvaluationError as PlantEvaluationError)
from .plant_pool import model_exchange_plant as model_exchange_plant

__all__ = ["COUPLINGS", "ControllerDescription", "ControllerFmuError", "Coupling", "FmiStatus", "FmuBuildError",
           "HybridPlant", "ModelExchangePlant", "Plant", "PlantError", "PlantEvaluationError",
           "build_fmu", "built_fmu", "describe_controller_fmu", "fmu_path", "model_exchange_plant",
           "resolve_fmu"]
