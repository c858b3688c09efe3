"""The ``scara-cosim forensics`` sub-command: fit the hypotheses about the paper's numbers, write forensics.json."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from scara_cosim.analysis.settings import FORENSICS_QUICK_T_END
from scara_cosim.study import PAPER_CONTROLLERS

from scara_cosim.app.cli.arguments import add_engine_flags, writable_dir
from scara_cosim.app.cli.common import progress
from scara_cosim.app.output_folder import add_folder_flags, finish_phase, one_phase_folder

# The forensics (scipy's optimiser, the continuous loop's solve_ivp) load in the handler:
# the parser names the rows by the paper's controllers, which are the rows of its Table 1
# (tests/test_startup.py checks they are the forensics' rows).

# register and handle are reached through program.COMMANDS, not through a face: every
# command module has the two, and they are no name a user imports.
__all__: list[str] = []


def _rows(text: str) -> tuple[str, ...]:
    from scara_cosim.analysis.forensics import parse_rows

    try:
        return parse_rows(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def register(sub) -> None:
    """Add ``forensics`` to the sub-command set ``sub``."""
    p = sub.add_parser(
        "forensics", help="fit hypotheses about what the paper ran to its Table 1",
        description="For each row of the paper's Table 1, named hypotheses (modelling "
                    "choices with a few free parameters) fitted to its four indexes by "
                    "least squares on log(ours / paper); then the FP tolerance criteria of "
                    "experiment 2. Writes DIR/forensics.json and a figure of the residuals.")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--quick", action="store_true",
                   help=f"{FORENSICS_QUICK_T_END:g} s runs and light fits: checks the "
                        "pipeline, explains nothing")
    p.add_argument("--rows", type=_rows, default=PAPER_CONTROLLERS, metavar="LIST",
                   help="comma-separated rows of Table 1 (default all: "
                        f"{','.join(PAPER_CONTROLLERS)})")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    add_engine_flags(p, "; 1 runs everything in this process")
    add_folder_flags(p)
    p.set_defaults(func=handle)


def handle(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """Fit every row asked for; write forensics.json and its figure; print each row's sentence."""
    args.out = writable_dir(parser, args.out)
    folder = one_phase_folder(parser, args, "forensics")
    if folder is None:
        return 0
    files = _fit(args)
    finish_phase(folder, files)
    return 0


def _fit(args) -> list[Path]:
    """The forensics phase on the engine, its sentences printed; the files written."""
    from scara_cosim.analysis.forensics import row_sentence
    from scara_cosim.analysis.forensics.engine_map import FORENSICS_MODULES
    from scara_cosim.app.reproduction.forensics import forensics_phase
    from scara_cosim.engine import Engine
    from scara_cosim.study.context import RunContext

    with Engine.for_batch(args.workers, args.scheduler, preload=FORENSICS_MODULES) as engine:
        run = RunContext.create(engine, fmu=args.fmu, stepper=args.stepper,
                                progress=lambda label, unit="runs": progress(args, label, unit))
        data, files = forensics_phase(run, args.out, rows=args.rows, quick=args.quick)
    if not args.quiet:
        for row in args.rows:
            print(row_sentence(row, data))
        print(f"wrote {', '.join(str(p) for p in files.values())}; {data['runs']} runs, "
              f"wall time {data['wall_time']:.1f} s", file=sys.stderr)
    return list(files.values())
