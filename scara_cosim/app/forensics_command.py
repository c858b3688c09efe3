"""The ``scara-cosim forensics`` sub-command: fit the hypotheses about the paper's numbers, write forensics.json."""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from analysis.forensics.catalogue import ROWS
from analysis.forensics.fit import Mapper, serial_map
from analysis.forensics.pipeline import (QUICK_T_END, parse_rows, run_forensics,
                                         write_forensics_outputs)
from analysis.forensics.verdict import row_sentence

__all__ = ["add_forensics", "cmd_forensics", "parallel_map", "forensics_phase"]


def _rows(text: str) -> tuple[str, ...]:
    try:
        return parse_rows(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_forensics(sub) -> None:
    """Register the sub-command on an ``add_subparsers`` object."""
    p = sub.add_parser(
        "forensics", help="fit hypotheses about what the paper ran to its Table 1",
        description="For each row of the paper's Table 1, named hypotheses (modelling "
                    "choices with a few free parameters) fitted to its four indexes by "
                    "least squares on log(ours / paper); then the FP tolerance criteria of "
                    "experiment 2. Writes DIR/forensics.json and a figure of the residuals.")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--quick", action="store_true",
                   help=f"{QUICK_T_END:g} s runs and light fits: checks the pipeline, "
                        "explains nothing")
    p.add_argument("--rows", type=_rows, default=tuple(ROWS), metavar="LIST",
                   help=f"comma-separated rows of Table 1 (default all: {','.join(ROWS)})")
    p.add_argument("--workers", type=int, default=2,
                   help="processes for independent runs (default 2)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")


@contextlib.contextmanager
def parallel_map(workers: int) -> Iterator[Mapper]:
    """A map over ``workers`` processes (this process alone for 1), kept open for a phase."""
    if workers <= 1:
        yield serial_map
        return
    with ProcessPoolExecutor(max_workers=workers) as pool:
        yield lambda fn, items: list(pool.map(fn, items))


def forensics_phase(out: Path, *, rows=tuple(ROWS), quick: bool = False, workers: int = 2,
                    fmu: str | None = None,
                    progress: Callable[[str], Callable[[int, int], None] | None] | None = None
                    ) -> tuple[dict, dict[str, Path]]:
    """Run the forensics on ``workers`` processes and write its files into ``out``.

    Returns the forensics.json content and the files written (name to path).
    """
    with parallel_map(workers) as mapper:
        # Fits advance one residual at a time: a few per worker keep every worker busy.
        data = run_forensics(rows, quick=quick, mapper=mapper, concurrency=2 * workers,
                             fmu=fmu, progress=progress)
    return data, write_forensics_outputs(out, data)


def cmd_forensics(parser: argparse.ArgumentParser, args, progress_bar) -> int:
    """Handler: ``progress_bar(label, quiet)`` makes the progress callbacks."""
    data, files = forensics_phase(args.out, rows=args.rows, quick=args.quick,
                                  workers=args.workers, fmu=args.fmu,
                                  progress=lambda label: progress_bar(label, args.quiet))
    if not args.quiet:
        for row in args.rows:
            print(row_sentence(row, data))
        print(f"wrote {', '.join(str(p) for p in files.values())}; {data['runs']} runs, "
              f"wall time {data['wall_time']:.1f} s", file=sys.stderr)
    return 0
