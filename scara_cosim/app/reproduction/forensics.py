"""The forensics phase of the reproduction: the hypotheses about the paper's numbers fitted on the engine, forensics.json and its figure."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from scara_cosim.fmi import resolve_fmu
from scara_cosim.study import PAPER_CONTROLLERS

if TYPE_CHECKING:
    from scara_cosim.engine import Engine
    from scara_cosim.report import Drawer

__all__ = ["forensics_phase"]


def forensics_phase(out: Path, engine: Engine, *, rows: Sequence[str] = PAPER_CONTROLLERS,
                    quick: bool = False, fmu: str | None = None,
                    progress: Callable[..., Callable[[int, int], None] | None] | None = None,
                    stepper: str = "auto", drawer: Drawer | None = None
                    ) -> tuple[dict, dict[str, Path]]:
    """Run the forensics on ``engine`` and write its files into ``out``.

    ``stepper`` is the step engine of every sampled run (scara_cosim.sim.steppers.STEPPERS);
    ``drawer`` draws the figure (here, before returning, when omitted). Returns the
    forensics.json content and the files written (name to path).
    """
    from scara_cosim.analysis.forensics import (engine_concurrency, engine_mapper, run_forensics,
                                    write_forensics_outputs)

    fmu = str(resolve_fmu(fmu))
    data = run_forensics(rows, quick=quick, mapper=engine_mapper(engine, fmu, stepper),
                         concurrency=engine_concurrency(engine), fmu=fmu,
                         progress=(lambda label: progress(f"forensics {label}", "parts"))
                         if progress else None)
    return data, write_forensics_outputs(out, data, drawer)
