"""The runs of a sweep: their coordinates, run_id hashes, sampled plant values and result columns."""

from __future__ import annotations

import dataclasses
import hashlib
import json

from .sampling import draw_factor
from .spec import SweepSpec

__all__ = ["SweepRun", "run_id", "plan_runs", "quantity_columns", "gain_columns",
           "RESULT_COLUMNS", "columns"]

#: Result columns after the quantities, in the order of the Parquet files.
RESULT_COLUMNS = ("status", "reason", "ise_x", "ise_y", "itse_x", "itse_y", "max_error",
                  "t_fail", "wall_time", "loop")


@dataclasses.dataclass(frozen=True)
class SweepRun:
    """One run of a sweep.

    Attributes
    ----------
    run_id : str
        Hash of the spec and the coordinates (controller, grid point, sample).
    controller : str
        Study key.
    sample : int
        Monte Carlo sample index: it selects the plant and the noise.
    dt : float
        Communication step.
    gains : tuple of (name, value)
        Gridded gains of this point (the spec's fixed ones are in its controller spec).
    plant : tuple of (name, value)
        Absolute values of the uncertain parameters.
    """

    run_id: str
    controller: str
    sample: int
    dt: float
    gains: tuple = ()
    plant: tuple = ()


def run_id(spec_hash: str, controller: str, grid_point: dict, sample: int) -> str:
    """The run's identity: 16 hex digits of SHA-256 over the spec hash and the coordinates.

    It does not depend on the order runs are planned or executed in, so it is also the
    key that ``--resume`` skips by.
    """
    coords = json.dumps({"controller": controller, "grid": grid_point, "sample": sample},
                        sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(f"{spec_hash}|{coords}".encode("utf-8")).hexdigest()[:16]


def _plant_values(spec: SweepSpec, sample: int) -> tuple:
    return tuple((u.name, u.nominal * draw_factor(u.distribution, u.param_dict(), spec.seed,
                                                  sample, u.name))
                 for u in spec.uncertain)


def plan_runs(spec: SweepSpec) -> list[SweepRun]:
    """Every run, in the table's order: controller, then grid point, then sample."""
    h = spec.hash()
    plants = [_plant_values(spec, s) for s in range(spec.samples)]
    out = []
    for key in spec.controllers:
        for point in spec.grid_of(key):
            coords = {k: (list(v) if isinstance(v, tuple) else v) for k, v in point.items()}
            gains = tuple((k, v) for k, v in point.items() if k != "dt")
            for sample in range(spec.samples):
                out.append(SweepRun(run_id(h, key, coords, sample), key, sample,
                                    point["dt"], gains, plants[sample]))
    return out


def gain_columns(spec: SweepSpec) -> dict[str, tuple[str, ...]]:
    """Gridded gain name to its column(s): ``kp``, or ``kp_1``, ``kp_2`` when a pair occurs."""
    values: dict[str, list] = {}
    for _, entries in spec.gain_grid:
        for name, vals in entries:
            values.setdefault(name, []).extend(vals)
    return {name: ((f"{name}_1", f"{name}_2") if any(isinstance(v, tuple) for v in vals)
                   else (name,)) for name, vals in values.items()}


def quantity_columns(spec: SweepSpec) -> tuple[str, ...]:
    """Columns of the gridded and uncertain quantities, holding absolute values."""
    cols = ["dt"] if spec.dt_gridded else []
    for names in gain_columns(spec).values():
        cols.extend(names)
    cols.extend(u.name for u in spec.uncertain)
    return tuple(cols)


def columns(spec: SweepSpec) -> tuple[str, ...]:
    """Every column of the results table, in order."""
    return ("run_id", "controller", "sample", *quantity_columns(spec), *RESULT_COLUMNS)
