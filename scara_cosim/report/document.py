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
    """A paragraph; `code` spans, **bold** and [links](target) are kept in both renderings."""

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


#: A reference to a page of the project's documentation, as the report's text writes it.
_DOCS_PAGE = re.compile(r"(?<![\w/.\[-])docs/([\w-]+\.md(?:#[\w-]+)?)")
_LINK = re.compile(r"\[([^\]\n]+)\]\(([^)\s]+)\)")


def _link_docs(text: str, docs: str | None) -> str:
    """Each ``docs/NAME.md`` outside `code` as a link to ``docs`` + NAME.md (none when None)."""
    if docs is None:
        return text
    parts = text.split("`")  # the odd parts are code spans: a path there stays as it is
    for i in range(0, len(parts), 2):
        parts[i] = _DOCS_PAGE.sub(lambda m: f"[{m.group(0)}]({docs}{m.group(1)})", parts[i])
    return "`".join(parts)


def _unlinked(text: str) -> str:
    """[text](target) as its text only: for a copy away from the files it links to."""
    return _LINK.sub(r"\1", text)


def to_markdown(blocks: Sequence[Block], figures: bool = True, docs: str | None = None) -> str:
    """Markdown with figures as relative links (the PNGs sit beside the report).

    With ``figures=False`` each figure becomes a line naming its file instead, and each
    link its text, for a copy that lives away from the PNGs (docs/results.md). With
    ``docs`` (a folder's URL or relative path ending in "/"), each ``docs/NAME.md`` of the
    text links to that folder's NAME.md.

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
    if not figures:
        blocks = [_rewritten(b, _unlinked) for b in blocks]
    blocks = [_rewritten(b, lambda t: _link_docs(t, docs)) for b in blocks]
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


def _rewritten(block: Block, change) -> Block:
    """``block`` with ``change`` applied to each of its texts (a figure's path excepted)."""
    if isinstance(block, Text):
        return Text(change(block.text))
    if isinstance(block, Bullets):
        return Bullets(tuple(change(i) for i in block.items))
    if isinstance(block, Table):
        return Table(tuple(change(h) for h in block.header),
                     tuple(tuple(change(c) for c in row) for row in block.rows),
                     change(block.caption))
    if isinstance(block, Figure):
        return Figure(block.path, change(block.caption))
    return block


def _inline(text: str) -> str:
    """Escape, then turn `code`, **bold** and [text](target) into HTML."""
    text = html.escape(text)
    text = re.sub(r"`([^`]+)`", r"<code>\1</code>", text)
    text = re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", text)
    return _LINK.sub(r'<a href="\2">\1</a>', text)


_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 72rem; margin: 2rem auto; padding: 0 1rem;
       line-height: 1.45; color: #222; overflow-wrap: break-word; }
code, a { overflow-wrap: anywhere; }
td code, th code, td a, th a { overflow-wrap: normal; }
.table-box { overflow-x: auto; margin: 0.5rem 0 1.2rem; container-type: inline-size; }
.table-box caption { max-width: 100cqw; box-sizing: border-box; }
table { border-collapse: collapse; font-size: 0.9rem; }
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
# break-word breaks a word only when it cannot fit on a line of its own; in a table it
# leaves each column as wide as its longest word (anywhere would let the layout squeeze a
# column and split "condition" or "0.03218" in it), so a table wider than the page
# scrolls in its own box instead. Code and links may break anywhere in running text
# (a long path), but not in a cell: there they widen the table, which then scrolls.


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


def to_html(blocks: Sequence[Block], title: str, docs: str | None = None) -> str:
    """One self-contained HTML page: inline style, every figure embedded as base64.

    Every heading has an id, and a table of contents linking to them follows the title
    (or opens the page when there is no level-1 heading first). Each table sits in a box
    of its own that scrolls sideways when the table is wider than the page. ``docs`` links
    the text's ``docs/NAME.md`` references, as in :func:`to_markdown`.
    """
    blocks = [_rewritten(b, lambda t: _link_docs(t, docs)) for b in blocks]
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
            out.append(f'<div class="table-box"><table>{cap}<thead><tr>{head}</tr></thead>'
                       f"<tbody>{body}</tbody></table></div>")
        elif isinstance(b, Figure):
            out.append(_figure_html(b))
        elif isinstance(b, Animation):  # its player, frames and script: plays on its own
            from .animation_html import embedded_fragment

            out.append(embedded_fragment(b.path, _inline(b.caption)))
    out += ["</body>", "</html>", ""]
    return "\n".join(out)
