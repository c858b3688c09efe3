"""The tests' harness and utilities: FMU drivers, C importers, build and platform helpers, checkers of the docs and the code."""
