"""Study layer: the paper's facts, its experiments, the FP search and the study's controllers."""

__all__: list[str] = []
