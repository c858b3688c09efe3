"""The comparison as files: compare.md, the self-contained compare.html, compare.json and the overlaid figures."""

from __future__ import annotations

import re
from pathlib import Path

from scara_cosim.report import Figure, Heading, Table, Text, to_html, to_markdown
from scara_cosim.sim.result_file import write_atomic, write_json

from scara_cosim.app.report_page.formatting import num, percent_difference
from scara_cosim.app.results.comparison import Comparison, gains_text
from scara_cosim.app.results.figures import plot_error_overlay, plot_path_overlay

__all__ = ["write_comparison", "comparison_blocks", "TITLE"]

TITLE = "scara-cosim: A against B"


def _slug(group: str) -> str:
    return re.sub(r"[^a-z0-9]+", "", group.lower())


def _group_blocks(comparison: Comparison, group: str, figures: dict) -> list:
    rows = [r for r in comparison.rows if r["group"] == group]
    blocks: list = [Heading(group[0].upper() + group[1:], 2)]
    if group in comparison.runs:
        blocks.append(Table(
            ("controller", "status A", "status B", "gains A", "gains B"),
            tuple((key, (s["a"] or {}).get("status", "-"), (s["b"] or {}).get("status", "-"),
                   gains_text(s["a"]), gains_text(s["b"]))
                  for key, s in comparison.runs[group].items()),
            "the runs and the gains each side used"))
    if rows:
        blocks.append(Table(("controller", "index", "A", "B", "B vs A"),
                            tuple((r["key"], r["index"], num(r["a"]), num(r["b"]),
                                   percent_difference(r["b"], r["a"])) for r in rows),
                            "B vs A: (B - A) / A"))
    for side, only in (("A", comparison.only_in_a), ("B", comparison.only_in_b)):
        if only.get(group):
            blocks.append(Text(f"Only in {side}: {', '.join(f'`{k}`' for k in only[group])}."))
    for path, caption in figures.get(group, ()):
        blocks.append(Figure(path, caption))
    return blocks


def comparison_blocks(comparison: Comparison, figures: dict | None = None) -> list:
    """The page's document blocks; ``figures`` maps a group to its (path, caption) pairs."""
    a, b = comparison.a, comparison.b
    blocks: list = [Heading(TITLE, 1),
                    Text(f"A: `{a.path}` ({a.kind}). B: `{b.path}` ({b.kind}). Differences are "
                         "(B - A) / A; A solid and B dashed in the figures.")]
    groups = dict.fromkeys([r["group"] for r in comparison.rows]
                           + [*comparison.only_in_a, *comparison.runs])
    for group in groups:
        blocks += _group_blocks(comparison, group, figures or {})
    return blocks


def write_comparison(comparison: Comparison, out: Path) -> dict[str, Path]:
    """Write compare.json, the figures, compare.md and compare.html into ``out``; returns
    name to path."""
    out.mkdir(parents=True, exist_ok=True)
    files = {"json": write_json(out / "compare.json", comparison.to_dict())}
    figures: dict = {}
    for group, pairs in comparison.overlays.items():
        errors = plot_error_overlay(pairs, out / f"compare_errors_{_slug(group)}.png",
                                    f"{group}: position errors, A solid, B dashed")
        paths = plot_path_overlay(pairs, out / f"compare_paths_{_slug(group)}.png",
                                  f"{group}: paths, A solid, B dashed")
        figures[group] = [(errors, f"{group}: x and y errors of A and B"),
                          (paths, f"{group}: end-effector paths of A and B")]
        files.update({f"errors {group}": errors, f"paths {group}": paths})
    blocks = comparison_blocks(comparison, figures)
    md, page = to_markdown(blocks), to_html(blocks, TITLE)
    files["md"] = write_atomic(out / "compare.md", lambda f: f.write(md))
    files["html"] = write_atomic(out / "compare.html", lambda f: f.write(page))
    return files
