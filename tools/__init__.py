"""The project's tools: the docs' generated regions, the import graph, the layer contract's run."""
