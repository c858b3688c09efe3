"""The face of scara_cosim.analysis.linear for editors and type checkers; lazy_loader reads its imports."""

from .closed_loop import (closed_loop_system as closed_loop_system,
                          controller_system as controller_system, plant_system as plant_system)
from .fp_stability import (FpSweep as FpSweep, StabilityLimit as StabilityLimit,
                           fp_table as fp_table, linear_stability_limit as linear_stability_limit,
                           sweep_fp as sweep_fp, time_domain_limits as time_domain_limits)
from .linearisation import (ANALYSED_CONTROLLERS as ANALYSED_CONTROLLERS,
                            ControllerPoles as ControllerPoles,
                            LinearisationPoint as LinearisationPoint,
                            controller_poles as controller_poles,
                            linearisation_points as linearisation_points,
                            nominal_poles as nominal_poles, point_poles as point_poles)
from .surface import (SurfaceAnalysis as SurfaceAnalysis, analyse_surface as analyse_surface,
                      surface_gains as surface_gains)

__all__ = ["ANALYSED_CONTROLLERS", "ControllerPoles", "FpSweep", "LinearisationPoint",
           "StabilityLimit", "SurfaceAnalysis", "analyse_surface", "closed_loop_system",
           "controller_poles", "controller_system", "fp_table", "linear_stability_limit",
           "linearisation_points", "nominal_poles", "plant_system", "point_poles", "surface_gains",
           "sweep_fp", "time_domain_limits"]
