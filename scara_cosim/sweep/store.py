"""The sweep's results on disk: Parquet chunk files written atomically, and the sweep.json manifest."""

from __future__ import annotations

import json
import os
import re
from collections.abc import Iterable, Mapping
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from .plan import columns, gain_columns
from .spec import SweepSpec

__all__ = ["StoreError", "RunStore", "schema", "read_runs", "MANIFEST",
           "grid_columns", "open_manifest"]

MANIFEST = "sweep.json"
_PART = re.compile(r"^part-(\d+)\.parquet$")
_STRINGS = ("run_id", "controller", "status", "reason", "loop")


class StoreError(RuntimeError):
    """The output folder holds something this sweep must not mix with; the message says what."""


def schema(spec: SweepSpec) -> pa.Schema:
    """The Parquet schema of a sweep's table: strings, the sample index, and float64."""
    fields = []
    for name in columns(spec):
        if name in _STRINGS:
            fields.append(pa.field(name, pa.string(), nullable=name in ("reason", "loop")))
        elif name == "sample":
            fields.append(pa.field(name, pa.int64(), nullable=False))
        else:
            fields.append(pa.field(name, pa.float64()))
    return pa.schema(fields)


def _fsync_dir(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class RunStore:
    """The ``runs/`` Parquet dataset of one sweep.

    Each :meth:`write` is one new file ``part-NNNNNN.parquet``: written under a hidden
    name (which Parquet readers skip), flushed, then renamed, so a reader or a killed
    sweep never sees half a file. A sweep killed at any moment loses only the runs it
    had not written yet.

    Parameters
    ----------
    out : Path
        The sweep's output folder (``runs/`` is made in it).
    spec : SweepSpec
    """

    def __init__(self, out: Path, spec: SweepSpec) -> None:
        # absolute: fmpy moves the working directory for a moment whenever a thread of
        # this process loads an FMU, and the store writes while others run
        self.out = Path(out).absolute()
        self.runs = self.out / "runs"
        self.schema = schema(spec)
        self.runs.mkdir(parents=True, exist_ok=True)
        for stale in self.runs.glob(".*.tmp"):
            stale.unlink()  # a write that a kill interrupted: its runs are redone
        self._next = 1 + max((int(m.group(1)) for m in map(_PART.match, self._names()) if m),
                             default=0)

    def _names(self) -> list[str]:
        return [p.name for p in self.runs.iterdir()]

    def parts(self) -> list[Path]:
        """The complete chunk files, in write order."""
        return sorted(p for p in self.runs.iterdir() if _PART.match(p.name))

    def run_ids(self) -> set[str]:
        """run_ids already stored.

        Raises
        ------
        StoreError
            If a run_id is stored twice (the store was written by something else).
        """
        ids: list[str] = []
        for part in self.parts():
            ids.extend(pq.read_table(part, columns=["run_id"]).column(0).to_pylist())
        unique = set(ids)
        if len(unique) != len(ids):
            raise StoreError(f"{self.runs} holds {len(ids) - len(unique)} duplicated run_id(s)")
        return unique

    def write(self, rows: Iterable[Mapping]) -> Path | None:
        """Append rows as one new chunk file; returns its path (None for no rows)."""
        rows = list(rows)
        if not rows:
            return None
        table = pa.Table.from_pylist(rows, schema=self.schema)
        final = self.runs / f"part-{self._next:06d}.parquet"
        tmp = self.runs / f".{final.name}.tmp"
        with open(tmp, "wb") as fh:
            pq.write_table(table, fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, final)
        _fsync_dir(self.runs)
        self._next += 1
        return final


def read_runs(out: str | Path) -> pd.DataFrame:
    """A sweep's table as a DataFrame, in run order (controller, grid point, sample).

    The order comes from ``sweep.json``; ``pandas.read_parquet(out / "runs")`` reads the
    same rows in the order their chunks finished.
    """
    out = Path(out)
    manifest = json.loads((out / MANIFEST).read_text(encoding="utf-8"))
    runs = out / "runs"
    if not any(_PART.match(p.name) for p in runs.iterdir()):
        return pd.DataFrame(columns=manifest["columns"])
    frame = pd.read_parquet(runs)[manifest["columns"]]
    order = {k: i for i, k in enumerate(manifest["spec"]["controllers"])}
    keys = ["_order"] + [c for c in manifest["grid_columns"] if c in frame] + ["sample"]
    frame = frame.assign(_order=frame["controller"].map(order))
    return (frame.sort_values(keys, kind="stable", na_position="first")
            .drop(columns="_order").reset_index(drop=True))


def grid_columns(spec: SweepSpec) -> list[str]:
    """The columns that tell grid points apart (dt and gridded gains)."""
    cols = ["dt"] if spec.dt_gridded else []
    for names in gain_columns(spec).values():
        cols.extend(names)
    return cols


def _changed_keys(old: Mapping, new: Mapping) -> list[str]:
    return sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))


def open_manifest(out: Path, spec: SweepSpec, fmu: Mapping, resume: bool) -> dict:
    """Check ``out`` for this sweep and return the manifest to write as ``sweep.json``.

    Parameters
    ----------
    out : Path
        Output folder.
    spec : SweepSpec
    fmu : mapping
        ``{"guid": ..., "sha256": ...}`` of the FMU the runs use.
    resume : bool
        Continue the sweep in ``out``.

    Raises
    ------
    StoreError
        Without ``resume`` when ``out`` already holds a sweep; with ``resume`` when the
        stored spec hash differs from this spec's (the message names the changed keys)
        or the model (FMU GUID) changed.
    """
    path = Path(out) / MANIFEST
    runs = Path(out) / "runs"
    has_parts = runs.is_dir() and any(_PART.match(p.name) for p in runs.iterdir())
    new = {"name": spec.name, "spec_hash": spec.hash(), "spec": spec.canonical(),
           "fmu": dict(fmu), "runs": spec.n_runs, "columns": list(columns(spec)),
           "grid_columns": grid_columns(spec), "status": "running"}
    if not path.exists():
        if has_parts:
            raise StoreError(f"{runs} holds results but {path} is missing; use another --out")
        return new
    if not resume:
        raise StoreError(f"{out} already holds a sweep ({path}); pass --resume to continue "
                         "it, or choose another --out")
    try:
        old = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise StoreError(f"cannot read {path}: {exc}") from None
    if old.get("spec_hash") != new["spec_hash"]:
        changed = _changed_keys(old.get("spec", {}), new["spec"])
        raise StoreError(f"the spec changed since {path} was written (hash "
                         f"{str(old.get('spec_hash'))[:12]} there, {new['spec_hash'][:12]} now; "
                         f"changed: {', '.join(changed) or 'unknown'}); --resume refuses to mix "
                         "them: restore the spec or choose another --out")
    if old.get("fmu", {}).get("guid") != fmu.get("guid"):
        raise StoreError(f"the model changed since {path} was written (FMU GUID "
                         f"{old.get('fmu', {}).get('guid')} there, {fmu.get('guid')} now)")
    return {**new, "created": old.get("created")}
