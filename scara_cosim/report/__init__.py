"""Report layer: the document model and the figures of runs."""
