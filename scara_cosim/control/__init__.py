"""Control layer: the controller interface, the control laws and their registry."""

from scara_cosim.control.base import CompiledLaw, Controller
from scara_cosim.control.joint_space import (PAPER_PDG_GAINS, PAPER_PD_GAINS, PD, InverseDynamics,
                                             PDFrictionCompensation)
from scara_cosim.control.registry import (CONTROLLERS, ControllerError, controller_label,
                                          is_fmu_path, is_import_path, make_controller,
                                          resolve_controller)
from scara_cosim.control.sliding_mode import (PAPER_SMCD_GAINS, SlidingModeDynamic,
                                              TaskSpaceSlidingMode)
from scara_cosim.control.surface_design import design_surface

__all__ = ["CONTROLLERS", "PAPER_PDG_GAINS", "PAPER_PD_GAINS", "PAPER_SMCD_GAINS", "PD",
           "CompiledLaw", "Controller", "ControllerError", "InverseDynamics",
           "PDFrictionCompensation", "SlidingModeDynamic", "TaskSpaceSlidingMode",
           "controller_label", "design_surface", "is_fmu_path", "is_import_path",
           "make_controller", "resolve_controller"]
