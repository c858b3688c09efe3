"""The face of scara_cosim.tune for editors and type checkers; lazy_loader reads its imports."""

from .report import (plot_pareto as plot_pareto, tune_blocks as tune_blocks,
                     write_tune_report as write_tune_report)
from .run import best_trial as best_trial, run_tuning as run_tuning
from .search import (RunOutcome as RunOutcome, Trial as Trial, TuneError as TuneError,
                     pareto_front as pareto_front, tune_controller as tune_controller)
from .spec import (TUNING_DIR as TUNING_DIR, GainRange as GainRange, TuneSpec as TuneSpec,
                   TuneSpecError as TuneSpecError, load_tune_spec as load_tune_spec,
                   parse_tune_spec as parse_tune_spec)

__all__ = ["TUNING_DIR", "GainRange", "RunOutcome", "Trial", "TuneError", "TuneSpec",
           "TuneSpecError", "best_trial", "load_tune_spec", "pareto_front", "parse_tune_spec",
           "plot_pareto", "run_tuning", "tune_blocks", "tune_controller", "write_tune_report"]
