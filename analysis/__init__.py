"""Linear analysis of the SR-800 closed loops: sliding surface, frozen-time poles, FP sweep."""

__all__ = ["surface", "closed_loop", "linearisation", "fp_sweep", "tasks", "plots", "pipeline"]
