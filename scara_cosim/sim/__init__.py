"""Simulation layer: the fixed-step co-simulation master, its signal log and the metrics."""

__all__: list[str] = []
