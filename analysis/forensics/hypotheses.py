"""A named hypothesis about what the paper ran: fixed modelling choices plus free parameters with bounds."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from types import MappingProxyType

from .runs import ForensicRun

__all__ = ["FreeParameter", "Hypothesis"]


@dataclasses.dataclass(frozen=True)
class FreeParameter:
    """One parameter a fit may move.

    Attributes
    ----------
    name : str
        Its name in the hypothesis (``"kp"``, ``"lp"``, ``"q01"``).
    lower, upper : float
        Bounds; strictly positive when ``log``.
    starts : tuple of float
        Start values for the multi-start fit, each within the bounds.
    log : bool
        Fit log(value) (gains spanning decades) instead of the value (angles).
    """

    name: str
    lower: float
    upper: float
    starts: tuple[float, ...]
    log: bool = True

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lower) and math.isfinite(self.upper)
                and self.lower < self.upper):
            raise ValueError(f"{self.name}: bounds ({self.lower}, {self.upper}) are not an interval")
        if self.log and self.lower <= 0.0:
            raise ValueError(f"{self.name}: a log-scaled parameter needs lower > 0, got {self.lower}")
        if not self.starts:
            raise ValueError(f"{self.name}: give at least one start value")
        for s in self.starts:
            if not self.lower <= s <= self.upper:
                raise ValueError(f"{self.name}: start {s} is outside [{self.lower}, {self.upper}]")

    def to_internal(self, value: float) -> float:
        """The coordinate the fit works in (log for a log-scaled parameter)."""
        return math.log(value) if self.log else float(value)

    def from_internal(self, u: float) -> float:
        """Inverse of :meth:`to_internal`, clipped to the bounds."""
        v = math.exp(u) if self.log else float(u)
        return min(self.upper, max(self.lower, v))


@dataclasses.dataclass(frozen=True)
class Hypothesis:
    """What the authors may have run for one row of Table 1.

    Attributes
    ----------
    row : str
        The paper's controller: "pd", "pdg", "id" or "smcd".
    name : str
        Short unique name (``"id-gains-no-friction"``).
    description : str
        One sentence of what is assumed.
    free : tuple of FreeParameter
        What the fit moves; empty for a hypothesis without free parameters.
    fixed : mapping
        The modelling choices held fixed, for the record (JSON-ready values).
    configure : callable
        ``configure(values) -> ForensicRun`` for a mapping of free-parameter values.
    notes : callable, optional
        ``notes(values) -> dict`` of derived facts for the record (e.g. whether an SMCD
        surface meets lp^2 > 4 ld li).
    local_fits : int
        Local fits to try from the best starts (more for landscapes with several basins).
    """

    row: str
    name: str
    description: str
    free: tuple[FreeParameter, ...]
    fixed: Mapping[str, object]
    configure: Callable[[Mapping[str, float]], ForensicRun]
    notes: Callable[[Mapping[str, float]], dict] | None = None
    local_fits: int = 1

    def __post_init__(self) -> None:
        names = [p.name for p in self.free]
        if len(set(names)) != len(names):
            raise ValueError(f"hypothesis {self.name!r}: free parameters repeat in {names}")
        object.__setattr__(self, "fixed", MappingProxyType(dict(self.fixed)))

    @property
    def n_free(self) -> int:
        """Number of free parameters."""
        return len(self.free)

    def start_points(self) -> list[dict[str, float]]:
        """Start points of the multi-start fit: the i-th start of every parameter together.

        Parameters with fewer starts repeat their last one. One point (``{}``) for a
        hypothesis without free parameters.
        """
        if not self.free:
            return [{}]
        n = max(len(p.starts) for p in self.free)
        return [{p.name: p.starts[min(i, len(p.starts) - 1)] for p in self.free}
                for i in range(n)]

    def config(self, values: Mapping[str, float]) -> ForensicRun:
        """The run for the free values ``values`` (every free parameter must be given)."""
        missing = [p.name for p in self.free if p.name not in values]
        if missing:
            raise ValueError(f"hypothesis {self.name!r} needs values for {missing}")
        return self.configure(dict(values))

    def internal(self, values: Mapping[str, float]) -> list[float]:
        """Fit coordinates of ``values``."""
        return [p.to_internal(values[p.name]) for p in self.free]

    def values(self, u: Sequence[float]) -> dict[str, float]:
        """Free values at fit coordinates ``u``."""
        return {p.name: p.from_internal(x) for p, x in zip(self.free, u)}
