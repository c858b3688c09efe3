"""The face of scara_cosim.analysis.poles for editors and type checkers; lazy_loader reads its imports."""

from .figures import (plot_max_real_vs_fp as plot_max_real_vs_fp, plot_pole_maps as plot_pole_maps,
                      plot_pole_migration as plot_pole_migration)
from .survey import analysis_blocks as analysis_blocks, run_analysis as run_analysis
from .tasks import (LimitSearch as LimitSearch, LoopAnalyses as LoopAnalyses, PolesAt as PolesAt,
                    SampledAnalyses as SampledAnalyses, SampledAt as SampledAt,
                    SampledLimitSearch as SampledLimitSearch, analyse_loops as analyse_loops,
                    analyse_sampled_loops as analyse_sampled_loops)

__all__ = ["LimitSearch", "LoopAnalyses", "PolesAt", "SampledAnalyses", "SampledAt",
           "SampledLimitSearch", "analyse_loops", "analyse_sampled_loops", "analysis_blocks",
           "plot_max_real_vs_fp", "plot_pole_maps", "plot_pole_migration", "run_analysis"]
