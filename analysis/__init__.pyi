"""The face of scara_cosim.analysis for editors and type checkers; lazy_loader reads its imports."""

from . import forensics as forensics, linear as linear, poles as poles, sampled as sampled
from .linear.fp_stability import (fp_table as fp_table,
                                  linear_stability_limit as linear_stability_limit,
                                  sweep_fp as sweep_fp, time_domain_limits as time_domain_limits)
from .linear.linearisation import (ControllerPoles as ControllerPoles,
                                   controller_poles as controller_poles,
                                   linearisation_points as linearisation_points)
from .linear.surface import (SurfaceAnalysis as SurfaceAnalysis,
                             analyse_surface as analyse_surface, surface_gains as surface_gains)
from .poles.survey import analysis_blocks as analysis_blocks, run_analysis as run_analysis
from .sampled.loops import analyse_sampled as analyse_sampled
from .sampled.survey import run_sampled_analysis as run_sampled_analysis

__all__ = ["ControllerPoles", "SurfaceAnalysis", "analyse_sampled", "analyse_surface",
           "analysis_blocks", "controller_poles", "forensics", "fp_table", "linear",
           "linear_stability_limit", "linearisation_points", "poles", "sampled", "surface_gains",
           "sweep_fp", "time_domain_limits", "run_analysis", "run_sampled_analysis"]
