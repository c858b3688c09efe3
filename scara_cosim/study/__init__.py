"""Study layer: the paper's facts, its experiments, the FP search and the study's controllers."""
