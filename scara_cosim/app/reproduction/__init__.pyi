"""The face of scara_cosim.app.reproduction for editors and type checkers; lazy_loader reads its imports."""

from .forensics import forensics_phase as forensics_phase
from .outputs import write_experiment_outputs as write_experiment_outputs
from .phases import PHASES as PHASES, run_reproduction as run_reproduction
from .results import StudyResults as StudyResults
from .uncertainty import (UncertaintyStudy as UncertaintyStudy, run_uncertainty as run_uncertainty,
                          uncertainty_spec as uncertainty_spec)

__all__ = ["PHASES", "StudyResults", "UncertaintyStudy", "forensics_phase", "run_reproduction",
           "run_uncertainty", "uncertainty_spec", "write_experiment_outputs"]
