"""A small document model (headings, text, tables, figures, animations) rendered to Markdown and to HTML."""

from __future__ import annotations

import base64
import dataclasses
import html
import re
from collections.abc import Sequence
from pathlib import Path

__all__ = ["Heading", "Text", "Bullets", "Table", "Figure", "Animation", "to_markdown", "to_html"]


@dataclasses.dataclass(frozen=True)
class Heading:
    """A section title; level 1 is the document's."""

    text: str
    level: int = 2


@dataclasses.dataclass(frozen=True)
class Text:
    """A paragraph; `code` spans and **bold** are kept in both renderings."""

    text: str


@dataclasses.dataclass(frozen=True)
class Bullets:
    """A bulleted list of paragraphs."""

    items: tuple[str, ...]


@dataclasses.dataclass(frozen=True)
class Table:
    """A table with a header row; cells are strings."""

    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    caption: str = ""


@dataclasses.dataclass(frozen=True)
class Figure:
    """A PNG next to the report, embedded in the HTML."""

    path: Path
    caption: str


@dataclasses.dataclass(frozen=True)
class Animation:
    """An animation page next to the report (``animate``'s HTML), its player embedded in the HTML."""

    path: Path
    caption: str


Block = Heading | Text | Bullets | Table | Figure | Animation


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def to_markdown(blocks: Sequence[Block], figures: bool = True) -> str:
    """Markdown with figures as relative links (the PNGs sit beside the report).

    With ``figures=False`` each figure becomes a line naming its file instead, for a copy
    that lives away from the PNGs (docs/results.md).

    See Also
    --------
    to_html : the same blocks as an HTML page.

    Examples
    --------
    >>> from scara_cosim.report import Heading, Table, Text, to_markdown
    >>> print(to_markdown([Heading("Runs"), Text("Two runs."),
    ...                    Table(("controller", "ISE"), (("pd", "0.016"),))]))
    ## Runs
    <BLANKLINE>
    Two runs.
    <BLANKLINE>
    | controller | ISE |
    |---|---|
    | pd | 0.016 |
    <BLANKLINE>
    """
    out: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            out += ["#" * b.level + " " + b.text, ""]
        elif isinstance(b, Text):
            out += [b.text, ""]
        elif isinstance(b, Bullets):
            out += [f"- {item}" for item in b.items] + [""]
        elif isinstance(b, Table):
            if b.caption:
                out += [f"*{b.caption}*", ""]
            out.append("| " + " | ".join(_md_cell(h) for h in b.header) + " |")
            out.append("|" + "---|" * len(b.header))
            out += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in b.rows]
            out.append("")
        elif isinstance(b, Figure) and figures:
            out += [f"![{b.caption}]({b.path.name})", "", f"*{b.caption}*", ""]
        elif isinstance(b, Figure):
            out += [f"*Figure: {b.caption} (`{b.path.name}` in the reproduce output).*", ""]
        elif isinstance(b, Animation) and figures:
            out += [f"[Animation: {b.caption}]({b.path.name})", ""]
        elif isinstance(b, Animation):
            out += [f"*Animation: {b.caption} (`{b.path.name}` in the reproduce output).*", ""]
    return "\n".join(out)


def _inline(text: str) -> str:
    """Escape, then turn `code` and **bold** into HTML."""
    text = html.escape(text)
    text = re.sub(r"`([^`]+)`", r"<code>\1</code>", text)
    return re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", text)


_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 72rem; margin: 2rem auto; padding: 0 1rem;
       line-height: 1.45; color: #222; overflow-wrap: anywhere; }
table { border-collapse: collapse; margin: 0.5rem 0 1.2rem; font-size: 0.9rem; max-width: 100%; }
th, td { border: 1px solid #bbb; padding: 0.2rem 0.5rem; text-align: right; }
th { background: #eee; } td:first-child, th:first-child { text-align: left; }
caption { caption-side: top; font-style: italic; text-align: left; padding-bottom: 0.3rem; }
figure { margin: 1rem 0 1.6rem; }
figure img { max-width: 100%; height: auto; border: 1px solid #ddd; box-sizing: border-box; }
figcaption { font-style: italic; font-size: 0.9rem; }
code { background: #f3f3f3; padding: 0 0.2rem; }
nav.toc { border: 1px solid #ddd; background: #fafafa; padding: 0.4rem 1rem; margin: 1rem 0; }
nav.toc ul { list-style: none; padding-left: 0; margin: 0.3rem 0; }
nav.toc li.toc-3 { padding-left: 1.5rem; } nav.toc li.toc-4 { padding-left: 3rem; }
"""
# overflow-wrap: anywhere (inherited by every cell; not break-word) also lowers a cell's
# min-content width, so a table with a long unbroken cell or file name shrinks to the page
# instead of widening it; a word breaks only where it would not fit otherwise.


def _figure_html(fig: Figure) -> str:
    data = base64.b64encode(Path(fig.path).read_bytes()).decode("ascii")
    return (f'<figure><img alt="{html.escape(fig.caption)}" '
            f'src="data:image/png;base64,{data}"><figcaption>{_inline(fig.caption)}'
            "</figcaption></figure>")


def _slug(text: str) -> str:
    """An anchor id from a heading's text: its words, lower case, joined by hyphens."""
    plain = re.sub(r"[`*']", "", text).lower()
    return re.sub(r"[^a-z0-9]+", "-", plain).strip("-") or "section"


def _heading_ids(blocks: Sequence[Block]) -> dict[int, str]:
    """A unique id for each heading, keyed by its index in ``blocks``.

    Repeated titles (a controller's name under two sections) get -2, -3, ... so every
    table-of-contents link lands on its own heading.
    """
    ids: dict[int, str] = {}
    taken: set[str] = set()
    for i, b in enumerate(blocks):
        if isinstance(b, Heading):
            base = candidate = _slug(b.text)
            n = 1
            while candidate in taken:
                n += 1
                candidate = f"{base}-{n}"
            taken.add(candidate)
            ids[i] = candidate
    return ids


def _toc_html(blocks: Sequence[Block], ids: dict[int, str]) -> str:
    """The table of contents: a link to every section heading (the title's h1 excluded)."""
    items = [f'<li class="toc-{min(blocks[i].level, 4)}"><a href="#{ident}">'
             f"{_inline(blocks[i].text)}</a></li>"
             for i, ident in ids.items() if blocks[i].level > 1]
    if not items:
        return ""
    return '<nav class="toc"><strong>Contents</strong><ul>' + "".join(items) + "</ul></nav>"


def to_html(blocks: Sequence[Block], title: str) -> str:
    """One self-contained HTML page: inline style, every figure embedded as base64.

    Every heading has an id, and a table of contents linking to them follows the title
    (or opens the page when there is no level-1 heading first).
    """
    out = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
           '<meta name="viewport" content="width=device-width, initial-scale=1">',
           f"<title>{html.escape(title)}</title>", f"<style>{_STYLE}</style>", "</head>",
           "<body>"]
    ids = _heading_ids(blocks)
    toc = _toc_html(blocks, ids)
    if toc and not (blocks and isinstance(blocks[0], Heading) and blocks[0].level == 1):
        out.append(toc)
    for i, b in enumerate(blocks):
        if isinstance(b, Heading):
            out.append(f'<h{b.level} id="{ids[i]}">{_inline(b.text)}</h{b.level}>')
            if i == 0 and b.level == 1 and toc:
                out.append(toc)
        elif isinstance(b, Text):
            out.append(f"<p>{_inline(b.text)}</p>")
        elif isinstance(b, Bullets):
            out.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in b.items) + "</ul>")
        elif isinstance(b, Table):
            cap = f"<caption>{_inline(b.caption)}</caption>" if b.caption else ""
            head = "".join(f"<th>{_inline(h)}</th>" for h in b.header)
            body = "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in row) + "</tr>"
                           for row in b.rows)
            out.append(f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody>"
                       "</table>")
        elif isinstance(b, Figure):
            out.append(_figure_html(b))
        elif isinstance(b, Animation):  # its player, frames and script: plays on its own
            from .animation_html import embedded_fragment

            out.append(embedded_fragment(b.path, _inline(b.caption)))
    out += ["</body>", "</html>", ""]
    return "\n".join(out)
