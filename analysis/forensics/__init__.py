"""Reading the paper's numbers: named hypotheses about what its authors ran, fitted to Table 1."""

__all__ = ["runs", "hypotheses", "choices", "catalogue", "fit", "record", "consistency",
           "thresholds", "verdict", "blocks", "plots", "engine_map", "pipeline"]
