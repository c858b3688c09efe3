"""Model layer: plant parameters, kinematics, the nominal dynamics and the reference trajectory."""

from scara_cosim.model.dynamics import NominalModel, fp_ceiling, fp_ceiling_at, inertia_matrix
from scara_cosim.model.kinematics import forward_kinematics, inverse_kinematics, jacobian
from scara_cosim.model.parameters import (INPUT_NAMES, OUTPUT_NAMES, STATE_NAMES, ParameterError,
                                          PlantParameters, Variable, nominal_parameters,
                                          plant_variables)
from scara_cosim.model.trajectory import COLUMNS, FlowerTrajectory, ReferenceTable

__all__ = ["COLUMNS", "INPUT_NAMES", "OUTPUT_NAMES", "STATE_NAMES", "FlowerTrajectory",
           "NominalModel", "ParameterError", "PlantParameters", "ReferenceTable", "Variable",
           "forward_kinematics", "fp_ceiling", "fp_ceiling_at", "inertia_matrix",
           "inverse_kinematics", "jacobian", "nominal_parameters", "plant_variables"]
