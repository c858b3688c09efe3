"""The face of scara_cosim.report for editors and type checkers; lazy_loader reads its imports."""

from .document import (Animation as Animation, Bullets as Bullets, Figure as Figure,
                       Heading as Heading, Table as Table, Text as Text, to_html as to_html,
                       to_markdown as to_markdown)
from .animation import write_arm_animation as write_arm_animation
from .arm_frames import ArmRun as ArmRun, arm_frames as arm_frames
from .drawing import Drawer as Drawer
from .figure_file import new_figure as new_figure, save_figure as save_figure
from .legends import legend_overlaps as legend_overlaps
from .figures import (plot_errors as plot_errors, plot_fp_search as plot_fp_search,
                      plot_tracking as plot_tracking)
from .run_plot import plot_run as plot_run
from .sweep import sweep_blocks as sweep_blocks, write_sweep_report as write_sweep_report

__all__ = ["Animation", "ArmRun", "Bullets", "Drawer", "Figure", "Heading", "Table", "Text",
           "arm_frames", "legend_overlaps", "new_figure", "plot_errors", "plot_fp_search",
           "plot_run", "plot_tracking", "save_figure", "sweep_blocks", "to_html", "to_markdown",
           "write_arm_animation", "write_sweep_report"]
