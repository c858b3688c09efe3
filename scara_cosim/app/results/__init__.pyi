"""The face of scara_cosim.app.results for editors and type checkers; lazy_loader reads its imports."""

from .comparison import Comparison as Comparison, compare_results as compare_results
from .reader import load_results as load_results
from .records import (Analysis as Analysis, FpSearch as FpSearch, Results as Results,
                      ResultsError as ResultsError, Run as Run, SweepResults as SweepResults,
                      TunedController as TunedController, Tuning as Tuning)

__all__ = ["Analysis", "Comparison", "FpSearch", "Results", "ResultsError", "Run",
           "SweepResults", "TunedController", "Tuning", "compare_results", "load_results"]
