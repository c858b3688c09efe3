"""The quick reproduction end to end: every file, a self-contained HTML report, live numbers."""

import json
import re
from pathlib import Path

import pytest

from scara_cosim.report.document import Figure, Heading, Table, Text, to_html, to_markdown
from scara_cosim.study.paper import PAPER_TABLE1

ROOT = Path(__file__).resolve().parents[1]
KEYS = ("pd", "pdg", "id", "smcd", "smcd-task", "smcd-designed")


@pytest.fixture(scope="module")
def quick_run(quick_reproduction):
    return quick_reproduction


def test_quick_mode_writes_every_file(quick_run):
    expected = ["table1.json", "experiment2.json", "robustness.json", "probes.json",
                "poles.json", "analysis.md", "report.md", "report.html",
                "fig3_tracking.png", "fig4_errors.png", "fig5_tracking_perturbed.png",
                "fig6_errors_perturbed.png", "fp_search.png", "pole_map.png",
                "pole_migration.png", "max_real_vs_fp.png", "uncertainty_success.png",
                "uncertainty_ise_ecdf.png", "uncertainty/summary.json", "uncertainty/sweep.json",
                "uncertainty/spec.toml"]
    expected += [f"experiment{n}_{k}.csv" for n in (1, 2) for k in KEYS]
    missing = [name for name in expected if not (quick_run / name).is_file()]
    assert missing == []
    table1 = json.loads((quick_run / "table1.json").read_text())
    assert list(table1) == list(KEYS)
    for entry in table1.values():  # the run-result format of docs/result-files.md
        assert {"controller", "t_end", "dt", "status", "ise", "itse"} <= set(entry)
        assert set(entry["ise"]) == {"x", "y"} and set(entry["itse"]) == {"x", "y"}


def _cells(html_text, header_fragment):
    """Rows of the first table whose header contains header_fragment."""
    for table in re.findall(r"<table>.*?</table>", html_text, re.S):
        head = re.search(r"<thead>(.*?)</thead>", table, re.S).group(1)
        if header_fragment in head:
            return [re.findall(r"<td>(.*?)</td>", row)
                    for row in re.findall(r"<tr>(.*?)</tr>", table.split("<tbody>")[1], re.S)]
    return None


def test_html_has_table1_robustness_and_every_figure_embedded(quick_run):
    page = (quick_run / "report.html").read_text()
    rows = _cells(page, "X paper")
    assert rows, "no Table 1 with the paper's column"
    table1 = json.loads((quick_run / "table1.json").read_text())
    pd_ise = next(r for r in rows if r[0] == "PD" and r[1] == "ISE")
    assert pd_ise[2] == f"{table1['pd']['ise']['x']:.4g}"          # ours
    assert pd_ise[3] == f"{PAPER_TABLE1['pd']['ise'][0]:.4g}"      # the paper's
    assert _cells(page, "largest tolerated FP (ours)"), "no robustness table"
    embedded = re.findall(r'<img [^>]*src="([^"]+)"', page)
    assert embedded and all(src.startswith("data:image/png;base64,") for src in embedded)
    figures_md = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", (quick_run / "report.md").read_text())
    assert len(embedded) == len(figures_md)
    # every figure the run drew is in the report
    assert set(figures_md) == {p.name for p in quick_run.glob("*.png")}
    assert {"fig3_tracking.png", "fig4_errors.png", "fig5_tracking_perturbed.png",
            "fig6_errors_perturbed.png"} <= set(figures_md)
    assert "Where we differ from the paper, and why" in page


def _pd_ise_x(report_md):
    row = next(line for line in report_md.splitlines() if line.startswith("| PD")
               and "| ISE |" in line)
    return row.split("|")[3].strip(), row.split("|")[1].strip()


def test_a_changed_gain_changes_the_report(quick_run, tuned_reproduction):
    """``--controllers pd --gain pd:kp=60`` (the run shared with tests/test_tune.py, which
    adds a tuning study's section to its report)."""
    out = tuned_reproduction.out
    base_value, _ = _pd_ise_x((quick_run / "report.md").read_text())
    new_value, label = _pd_ise_x((out / "report.md").read_text())
    own = json.loads((out / "table1.json").read_text())["pd"]["ise"]["x"]
    assert new_value == f"{own:.4g}" != base_value
    assert label == "PD with kp=60.0"
    row = next(line for line in (out / "report.md").read_text().splitlines()
               if line.startswith("| PD with kp=60.0 | ISE |"))
    assert row.split("|")[4].strip() == "-"  # no longer compared with the paper's row
    # the uncertainty study runs the same controller with the same changed gain
    manifest = json.loads((out / "uncertainty" / "sweep.json").read_text())
    assert manifest["spec"]["controllers"] == ["pd"]
    assert manifest["spec"]["gains"] == {"pd": {"kp": 60.0}}
    summary = json.loads((out / "uncertainty" / "summary.json").read_text())
    assert [c["label"] for c in summary["controllers"]] == ["PD with kp=60.0"]
    assert not (out / "uncertainty" / "spec.toml").exists()  # no longer the file's spec


def test_the_uncertainty_section_shows_this_runs_sweep(quick_run):
    summary = json.loads((quick_run / "uncertainty" / "summary.json").read_text())
    page = (quick_run / "report.md").read_text()
    assert "## Beyond the paper: when more than FP is unknown" in page
    assert [c["key"] for c in summary["controllers"]] == ["pd", "pdg", "id", "smcd",
                                                         "smcd-designed"]
    lines = page.splitlines()
    for c in summary["controllers"]:
        row = next(line for line in lines if line.startswith(f"| {c['label']} | {c['runs']} |"))
        assert row.split("|")[3].strip() == f"{c['p_success']:.3g}"
    best = max(summary["controllers"], key=lambda c: c["p_success"])
    verdict = next(line for line in lines if line.startswith("Ranked by the probability"))
    assert f"{best['label']} (P = {best['p_success']:.2f}" in verdict


def test_document_renderers_escape_and_embed(tmp_path):
    png = tmp_path / "f.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\nfake")
    blocks = [Heading("A <b> & `c`", 1), Text("x < y and **bold**"),
              Table(("a|b", "c"), (("1", "<2>"),)), Figure(png, "cap")]
    md = to_markdown(blocks)
    assert "| a\\|b | c |" in md and "![cap](f.png)" in md
    page = to_html(blocks, "t")
    assert "&lt;b&gt; &amp; <code>c</code>" in page and "<strong>bold</strong>" in page
    assert "<td>&lt;2&gt;</td>" in page and "data:image/png;base64,iVBORw0KGgpmYWtl" in page


def test_quick_table1_offers_no_difference_with_the_papers(quick_run):
    from scara_cosim.app.report_page.sections import build_report

    lines = (quick_run / "report.md").read_text().splitlines()
    header = lines[lines.index("## Table 1: tracking without perturbation (experiment 1)") + 4]
    assert header == "| controller | index | X ours | X paper | Y ours | Y paper |"
    stored = json.loads((ROOT / "docs" / "results.json").read_text(encoding="utf-8"))
    full = next(b for b in build_report(stored) if isinstance(b, Table))
    assert not stored["quick"] and "X diff" in full.header and "Y diff" in full.header


def test_docs_references_and_links_in_both_renderings():
    blocks = [Text("See docs/sweep.md; `docs/model.md` is code; [a file](a.csv)."),
              Table(("docs/fmu.md",), (("1",),))]
    page = to_html(blocks, "t", docs="../docs/")
    assert '<a href="../docs/sweep.md">docs/sweep.md</a>;' in page
    assert "<code>docs/model.md</code>" in page and '<a href="a.csv">a file</a>' in page
    assert '<th><a href="../docs/fmu.md">docs/fmu.md</a></th>' in page
    md = to_markdown(blocks, docs="../docs/")
    assert "See [docs/sweep.md](../docs/sweep.md); `docs/model.md` is code; [a file](a.csv)." in md
    # a copy away from the files (docs/results.md) names them, links to none
    away = to_markdown(blocks, figures=False)
    assert "See docs/sweep.md; `docs/model.md` is code; a file." in away
