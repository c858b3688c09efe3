"""Report layer: the document model and the figures of runs."""

__all__: list[str] = []
