"""Batches of runs on Dask: the cluster connection, what each worker keeps, progress lines (docs/sweep.md)."""
