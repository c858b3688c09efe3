"""The face of scara_cosim.analysis.sampled for editors and type checkers; lazy_loader reads its imports."""

from .checks import CheckRun as CheckRun, LimitChecks as LimitChecks, check_limits as check_limits
from .discrete import (Limit as Limit, LoopSystems as LoopSystems, Margins as Margins,
                       dt_limit as dt_limit, loop_margins as loop_margins,
                       spectral_radius as spectral_radius, zoh as zoh)
from .figures import (plot_joint_loop as plot_joint_loop, plot_margins_vs_fp as plot_margins_vs_fp,
                      plot_radius_vs_dt as plot_radius_vs_dt)
from .loops import (SampledResult as SampledResult, analyse_sampled as analyse_sampled,
                    loop_systems as loop_systems, loop_dt_limit as loop_dt_limit,
                    sampled_fp_limit as sampled_fp_limit)
from .section import sampled_blocks as sampled_blocks
from .survey import run_sampled_analysis as run_sampled_analysis

__all__ = ["CheckRun", "Limit", "LimitChecks", "LoopSystems", "Margins", "SampledResult",
           "analyse_sampled", "check_limits", "dt_limit", "loop_systems", "loop_dt_limit",
           "loop_margins", "plot_joint_loop", "plot_margins_vs_fp", "plot_radius_vs_dt",
           "sampled_blocks", "sampled_fp_limit", "spectral_radius", "run_sampled_analysis", "zoh"]
