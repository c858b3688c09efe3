"""Sweeps on Dask: Monte Carlo robustness and grids over many runs, stored in Parquet (docs/sweep.md).

The names below load on first use, so that a Dask worker, which needs only the run code
(:mod:`scara_cosim.sweep.execute`), never imports pandas, matplotlib or the report.
"""

from importlib import import_module

__all__ = ["SpecError", "StoreError", "SweepOutcome", "SweepSpec",
           "ecdf", "load_spec", "parse_spec", "rank_correlation", "read_runs", "rerun",
           "run_sweep", "wilson_interval"]

_HOME = {"SweepOutcome": "runner",
         "rerun": "runner", "run_sweep": "runner", "SpecError": "spec", "SweepSpec": "spec",
         "load_spec": "spec", "parse_spec": "spec", "StoreError": "store",
         "read_runs": "store", "ecdf": "summary", "rank_correlation": "summary",
         "wilson_interval": "summary"}


def __getattr__(name: str):
    if name in _HOME:
        return getattr(import_module(f".{_HOME[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
