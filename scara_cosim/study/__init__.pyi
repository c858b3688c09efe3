"""The face of scara_cosim.study for editors and type checkers; lazy_loader reads its imports."""

from .context import RunContext as RunContext
from .experiments import (EXPERIMENTS as EXPERIMENTS, Experiment as Experiment,
                          ExperimentRun as ExperimentRun, experiment as experiment,
                          results_as_dicts as results_as_dicts, run_experiment as run_experiment,
                          run_task as run_task, run_tasks as run_tasks)
from .paper import (PAPER_CONTROLLERS as PAPER_CONTROLLERS, PAPER_LABELS as PAPER_LABELS,
                    PAPER_TABLE1 as PAPER_TABLE1)
from .robustness import (FailedSearch as FailedSearch, FpSearchResult as FpSearchResult,
                         ToleranceCriterion as ToleranceCriterion, search_all as search_all,
                         search_fp as search_fp)
from .specs import ControllerSpec as ControllerSpec, as_spec as as_spec, study_specs as study_specs

__all__ = ["EXPERIMENTS", "PAPER_CONTROLLERS", "PAPER_LABELS", "PAPER_TABLE1", "ControllerSpec",
           "Experiment", "ExperimentRun", "FailedSearch", "FpSearchResult", "RunContext", "ToleranceCriterion",
           "as_spec", "experiment", "results_as_dicts", "run_experiment", "run_task", "run_tasks",
           "search_all", "search_fp", "study_specs"]
