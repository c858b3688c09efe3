"""Simulation layer: the fixed-step co-simulation master, its signal log and the metrics."""
