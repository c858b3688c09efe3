"""The Dask worker plugin that carries the FMU to every worker (imported only when Dask runs)."""

from __future__ import annotations

from pathlib import Path

from distributed import WorkerPlugin

from .worker import WorkerContext, plugin_name

__all__ = ["PlantPlugin"]


class PlantPlugin(WorkerPlugin):
    """Dask worker plugin: writes the FMU into the worker's folder once, keeps a WorkerContext.

    It is sent to every worker, also to one that joins or is restarted later, so a worker
    never needs the client's file system. Registered as idempotent under a name made from
    the FMU's digest, so batches that share an FMU share the extraction.
    """

    idempotent = True

    def __init__(self, fmu_bytes: bytes, digest: str) -> None:
        self.fmu_bytes, self.digest = fmu_bytes, digest
        self.name = plugin_name(digest)
        self.context: WorkerContext | None = None

    def setup(self, worker) -> None:
        folder = Path(worker.local_directory) / "scara-cosim"
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"{self.digest[:16]}.fmu"
        path.write_bytes(self.fmu_bytes)
        self.context = WorkerContext(path)

    def teardown(self, worker) -> None:
        if self.context is not None:
            self.context.close()
