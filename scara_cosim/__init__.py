"""scara-cosim: co-simulation of the Bosch SR-800 SCARA plant FMU with Python controllers."""

from scara_cosim.model import PlantParameters, nominal_parameters, plant_variables

__all__ = ["PlantParameters", "nominal_parameters", "plant_variables"]
#: The package's version; pyproject.toml reads it from here (setuptools' dynamic attr).
__version__ = "0.1.0"
