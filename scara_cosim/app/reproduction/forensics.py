"""The forensics phase of the reproduction: the hypotheses about the paper's numbers fitted on the engine, forensics.json and its figure."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from scara_cosim.study import PAPER_CONTROLLERS

if TYPE_CHECKING:
    from scara_cosim.report import Drawer
    from scara_cosim.study import RunContext

__all__ = ["forensics_phase"]

#: What each progress line of the forensics counts (run_forensics names its parts).
_UNITS = {"hypotheses": "hypotheses", "FP criteria": "scans"}


def forensics_phase(run: RunContext, out: Path, *, rows: Sequence[str] = PAPER_CONTROLLERS,
                    quick: bool = False, drawer: Drawer | None = None
                    ) -> tuple[dict, dict[str, Path]]:
    """Run the forensics on ``run``'s engine, FMU and stepper (the step engine of every
    sampled run) and write its files into ``out``.

    ``drawer`` draws the figure (here, before returning, when omitted). Returns the
    forensics.json content and the files written (name to path).
    """
    from scara_cosim.analysis.forensics import run_forensics, write_forensics_outputs
    from scara_cosim.analysis.forensics.engine_map import engine_concurrency, engine_run_mapper

    data = run_forensics(rows, quick=quick,
                         mapper=engine_run_mapper(run.engine, run.fmu, run.stepper),
                         concurrency=engine_concurrency(run.engine), fmu=run.fmu,
                         progress=lambda label: run.bar(f"forensics {label}",
                                                        _UNITS.get(label, "parts")))
    return data, write_forensics_outputs(out, data, drawer)
