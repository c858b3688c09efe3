"""The face of scara_cosim.app.results for editors and type checkers; lazy_loader reads its imports."""

from .reader import load_results as load_results
from .records import (Analysis as Analysis, FpSearch as FpSearch, Results as Results,
                      ResultsError as ResultsError, Run as Run, SweepResults as SweepResults,
                      TunedController as TunedController, Tuning as Tuning)

__all__ = ["Analysis", "FpSearch", "Results", "ResultsError", "Run", "SweepResults",
           "TunedController", "Tuning", "load_results"]
