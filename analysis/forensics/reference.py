"""The flower reference of a forensic run, built once per process for each run length and step."""

from __future__ import annotations

import functools

import numpy as np

from scara_cosim.model import FlowerTrajectory, PlantParameters, ReferenceTable, nominal_parameters
from scara_cosim.sim.master import step_count

__all__ = ["SharedReference", "run_reference", "clear_references"]

# A full-length table (130,001 rows at 1 ms) is 12 MB, its rows as lists about 60 MB; a
# fit's dt is a free parameter, so only the last few (t_end, dt) are kept.
_KEPT = 4


class SharedReference(ReferenceTable):
    """A reference that every run of this process on the same grid shares: read only.

    Its arrays do not accept writes, and its rows as lists are made once; the master and
    the control laws only read rows.
    """

    @functools.cached_property
    def _lists(self) -> list[list[float]]:
        return self.rows.tolist()

    def rows_as_lists(self) -> list[list[float]]:
        return self._lists


@functools.lru_cache(maxsize=_KEPT)
def _build(t_end: float, dt: float, params: PlantParameters) -> SharedReference:
    # The grid and the table exactly as the master makes them for (t_end, dt).
    table = FlowerTrajectory().joint_references(
        np.arange(step_count(t_end, dt) + 1) * dt, params)
    table.t.setflags(write=False)
    table.rows.setflags(write=False)
    ref = SharedReference(table.t, table.rows)
    ref.rows_as_lists()  # made here, under the cache, rather than by the first run
    return ref


def run_reference(t_end: float, dt: float,
                  params: PlantParameters | None = None) -> SharedReference:
    """The paper's flower on ``k dt``, k = 0..n, as the master builds it for a run.

    Parameters
    ----------
    t_end, dt : float
        Run length and communication step in s.
    params : PlantParameters, optional
        Link lengths of the inverse kinematics; nominal when omitted (the master's
        default, whatever the plant's coefficients).
    """
    return _build(float(t_end), float(dt), nominal_parameters() if params is None else params)


def clear_references() -> None:
    """Forget the tables kept so far (they are rebuilt on next use)."""
    _build.cache_clear()
