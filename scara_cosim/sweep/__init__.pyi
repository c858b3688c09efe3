"""The face of scara_cosim.sweep for editors and type checkers; lazy_loader reads its imports."""

from .execute import SweepSetup as SweepSetup
from .plan import SweepRun as SweepRun, plan_runs as plan_runs
from .runner import SweepOutcome as SweepOutcome, rerun as rerun, run_sweep as run_sweep
from .spec import (STUDIES_DIR as STUDIES_DIR, SpecError as SpecError, SweepSpec as SweepSpec,
                   find_spec as find_spec, load_spec as load_spec, parse_spec as parse_spec,
                   shipped_studies as shipped_studies)
from .store import RunStore as RunStore, StoreError as StoreError, read_runs as read_runs
from .summary import summarize as summarize

__all__ = ["STUDIES_DIR", "RunStore", "SpecError", "StoreError", "SweepOutcome", "SweepRun",
           "SweepSetup", "SweepSpec", "find_spec", "load_spec", "parse_spec", "plan_runs",
           "read_runs", "rerun", "run_sweep", "shipped_studies", "summarize"]
