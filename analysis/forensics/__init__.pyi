"""The face of scara_cosim.analysis.forensics for editors and type checkers; lazy_loader reads its imports."""

from .blocks import forensics_blocks as forensics_blocks
from .catalogue import ROWS as ROWS, row_hypotheses as row_hypotheses
from .fit import FitResult as FitResult, fit_hypothesis as fit_hypothesis
from .fit_all import (FitSettings as FitSettings, parse_rows as parse_rows,
                      run_forensics as run_forensics, write_forensics as write_forensics,
                      write_forensics_outputs as write_forensics_outputs)
from .hypotheses import FreeParameter as FreeParameter, Hypothesis as Hypothesis
from .residual_figure import plot_residuals as plot_residuals
from .runs import ForensicRun as ForensicRun, RunIndexes as RunIndexes, run_indexes as run_indexes
from .thresholds import FpScan as FpScan, PerturbedRun as PerturbedRun, scan_fp as scan_fp
from .verdict import row_sentence as row_sentence, threshold_sentence as threshold_sentence

__all__ = ["ROWS", "FitResult", "FitSettings", "ForensicRun", "FpScan", "FreeParameter",
           "Hypothesis", "PerturbedRun", "RunIndexes", "fit_hypothesis", "forensics_blocks",
           "parse_rows", "plot_residuals", "row_hypotheses", "row_sentence", "run_forensics",
           "run_indexes", "scan_fp", "threshold_sentence", "write_forensics",
           "write_forensics_outputs"]
