"""The face of scara_cosim for editors and type checkers; lazy_loader reads its imports."""

from .app.results.reader import load_results as load_results
from .model import (PlantParameters as PlantParameters, nominal_parameters as nominal_parameters,
                    plant_variables as plant_variables)

__all__ = ["PlantParameters", "load_results", "nominal_parameters", "plant_variables"]
