"""The tables the commands print: figures at four significant digits with their units, rich on a terminal, aligned plain text otherwise."""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from typing import TextIO

# The command modules import these from here; they are no part of a face.
__all__: list[str] = []

#: Significant digits of a printed figure: the study's indexes agree with the paper's to
#: a few per cent at best, and the result files keep every digit.
DIGITS = 4


def figure(value, digits: int = DIGITS, scale: float = 1.0, missing: str = "-") -> str:
    """``value * scale`` at ``digits`` significant digits; ``missing`` for None or NaN.

    >>> figure(0.010316902329721465), figure(0.0367), figure(None, missing="none")
    ('0.01032', '0.03670', 'none')
    >>> figure(0.0012345, scale=1e3), figure(149857.49), figure(float("inf"))
    ('1.234', '1.499e+05', 'inf')
    """
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return missing
    return format(float(value) * scale, f"#.{digits}g")  # "#": trailing zeros are digits


def plain_table(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """The table as aligned columns, two spaces apart, numbers flush right.

    >>> print(plain_table(("controller", "ISE x (m^2 s)"), [("pd", "0.01032"), ("smcd", "1.5")]))
    controller  ISE x (m^2 s)
    pd                0.01032
    smcd                  1.5
    """
    widths = [max(len(str(c)) for c in column) for column in zip(headers, *rows)]
    # a column of figures is flush right, its header too, so the digits line up
    right = [bool(rows) and all(_numeric(str(r[i])) for r in rows) for i in range(len(headers))]

    def line(cells) -> str:
        return "  ".join(str(c).rjust(w) if r else str(c).ljust(w)
                         for c, w, r in zip(cells, widths, right)).rstrip()

    return "\n".join([line(headers), *(line(r) for r in rows)])


def _numeric(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return cell in ("-", "inf", "-inf")
    return True


def print_table(headers: Sequence[str], rows: Sequence[Sequence[str]], *, title: str = "",
                stream: TextIO | None = None) -> None:
    """Print the table: rich's box on a terminal, :func:`plain_table` when ``stream``
    (stdout by default) is a pipe or a file, so scripts and tests read plain lines."""
    stream = sys.stdout if stream is None else stream
    if not _isatty(stream):
        stream.write((f"{title}\n" if title else "") + plain_table(headers, rows) + "\n")
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title or None, title_justify="left")
    for i, name in enumerate(headers):
        numeric = bool(rows) and all(_numeric(str(r[i])) for r in rows)
        table.add_column(name, justify="right" if numeric else "left")
    for row in rows:
        table.add_row(*(str(c) for c in row))
    Console(file=stream, highlight=False).print(table)


def _isatty(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


def wrote(paths, stream: TextIO | None = None) -> None:
    """The one line naming the files a command wrote (nothing when there are none)."""
    names = [str(p) for p in paths if p is not None]
    if names:
        print(f"wrote {', '.join(names)}", file=sys.stdout if stream is None else stream)
