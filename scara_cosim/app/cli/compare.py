"""The ``compare`` command: two result folders or two run JSONs side by side, as a table or a page."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from scara_cosim.app.cli.arguments import writable_dir

# register and handle are reached through program.COMMANDS, not through a face: every
# command module has the two, and they are no name a user imports.
__all__: list[str] = []


def register(sub) -> None:
    """Add ``compare`` to the sub-command set ``sub``."""
    cmp = sub.add_parser(
        "compare", help="two results side by side: A, B and the difference in %%",
        description="Compare two result folders of any command (or two run JSONs): per "
                    "controller and index the values of A and B and (B - A) / A in %, the "
                    "FP searches, and the errors and paths overlaid. Without --out the "
                    "table is printed.")
    cmp.add_argument("a", metavar="A", type=Path,
                     help="result folder or run JSON: A, the baseline")
    cmp.add_argument("b", metavar="B", type=Path, help="result folder or run JSON: B")
    cmp.add_argument("--out", metavar="DIR", type=Path, default=None,
                     help="folder for compare.html, compare.md, compare.json and the "
                          "overlaid figures (default: print the table only)")
    cmp.set_defaults(func=handle)


def handle(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """Read both, compare, print the table or write the page; 1 and one line for a path
    that is no result, a damaged file, or two results with nothing in common."""
    from scara_cosim.app.results.comparison import compare_results
    from scara_cosim.app.results.reader import load_results
    from scara_cosim.app.results.records import ResultsError

    out = writable_dir(parser, args.out) if args.out is not None else None
    try:
        comparison = compare_results(load_results(args.a), load_results(args.b))
    except ResultsError as exc:
        print(f"scara-cosim: {exc}", file=sys.stderr)
        return 1
    if out is None:
        print("\n".join(comparison.lines()))
        return 0
    from scara_cosim.app.results.page import write_comparison

    files = write_comparison(comparison, out)
    print(f"wrote {files['html']} ({len(comparison.rows)} values compared), "
          f"{files['md'].name}, {files['json'].name}")
    return 0
