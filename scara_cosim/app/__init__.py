"""Application layer: the command line and the reproduce pipeline with its report."""

__all__: list[str] = []
