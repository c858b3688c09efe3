"""What every phase of one ``reproduce`` shares: the run context, the output folder, the drawer, quick or full."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING

from scara_cosim.study import RunContext

if TYPE_CHECKING:
    from scara_cosim.report import Drawer
    from scara_cosim.study import ControllerSpec

    from scara_cosim.app.output_folder import OutputFolder

__all__ = ["ReproductionContext"]


@dataclasses.dataclass(frozen=True, kw_only=True)
class ReproductionContext:
    """Made once by :func:`~scara_cosim.app.reproduction.phases.run_reproduction` when its
    engine and drawer are open, and handed to every phase.

    Attributes
    ----------
    run : RunContext
        Engine, FMU, stepper and progress lines of every run.
    out : Path
        The output folder, absolute (fmpy moves the working directory for a moment
        whenever a thread of this process loads an FMU).
    quick : bool
        Tenfold shorter runs and a coarser analysis.
    specs : tuple of ControllerSpec
        The controllers, in report order.
    drawer : Drawer
        Draws the figures (in a process of its own beside a cluster).
    folder : OutputFolder or None
        ``out`` as the command claimed it: each phase's end is recorded there, and with
        ``--resume`` a phase whose files are whole is kept.
    quiet : bool
        The uncertainty sweep draws no progress line of its own.
    """

    run: RunContext
    out: Path
    quick: bool
    specs: tuple[ControllerSpec, ...]
    drawer: Drawer
    folder: OutputFolder | None = None
    quiet: bool = True

    @property
    def labels(self) -> dict[str, str]:
        """Result key to the label tables and figures show."""
        return {s.key: s.label for s in self.specs}
