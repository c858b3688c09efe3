"""What every run of one command shares: the engine, the FMU, the stepper and the progress lines, fixed once at the top."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from scara_cosim.engine import Engine

__all__ = ["RunContext", "ProgressFactory", "no_progress"]

#: ``progress(label, unit)`` returns a ``(done, total)`` callback for one part, or None.
ProgressFactory = Callable[..., Callable[[int, int], None] | None]


def no_progress(label: str, unit: str = "runs") -> None:
    """The :data:`ProgressFactory` that shows nothing."""
    return None


@dataclasses.dataclass(frozen=True, kw_only=True)
class RunContext:
    """The values a command's runs share, resolved once (:meth:`create`) and handed down
    instead of being threaded through every signature.

    Attributes
    ----------
    engine : Engine
        Where the runs go (a Dask cluster or this process).
    fmu : str
        The plant FMU's path, resolved: every task and worker uses this one.
    stepper : str
        The master's step engine, one of :data:`scara_cosim.sim.steppers.STEPPERS`.
    progress : ProgressFactory
        Makes each part's progress callback (:func:`no_progress`: none).
    """

    engine: Engine
    fmu: str
    stepper: str = "auto"
    progress: ProgressFactory = no_progress

    @classmethod
    def create(cls, engine: Engine, *, fmu=None, stepper: str = "auto",
               progress: ProgressFactory | None = None) -> RunContext:
        """The context with its defaults applied here, once: the FMU located
        (:func:`~scara_cosim.fmi.build.resolve_fmu`), the stepper checked.

        Raises
        ------
        ValueError
            If ``stepper`` is not one of the steppers; the message names it.
        """
        from scara_cosim.fmi import resolve_fmu
        from scara_cosim.sim import STEPPERS

        if stepper not in STEPPERS:
            raise ValueError(f"stepper={stepper!r} is not one of {', '.join(STEPPERS)}")
        return cls(engine=engine, fmu=str(resolve_fmu(fmu)), stepper=stepper,
                   progress=progress or no_progress)

    def bar(self, label: str, unit: str = "runs") -> Callable[[int, int], None] | None:
        """The progress callback of one part (None: nothing shown)."""
        return self.progress(label, unit)
