"""A quick reproduce's report.html in Chromium via Playwright: figures, widths, contents."""

import os
import re
import shutil
import urllib.parse
import urllib.request
from pathlib import Path

import pytest

from scara_cosim.report.document import Figure, Heading, Table, Text, to_html

VIEWPORT = {"width": 1280, "height": 800}
#: The window widths a reader brings: a narrow laptop window, a laptop, a desktop.
WIDTHS = (800, 1280, 1920)

# Everything the page must satisfy, measured by the browser's own layout; one string per
# problem so a failure names the figure, table or link at fault.
_CHECKS_JS = r"""() => {
  const problems = [];
  const doc = document.documentElement, limit = doc.clientWidth;
  document.querySelectorAll('img').forEach((img, i) => {
    if (!img.complete || img.naturalWidth === 0 || img.naturalHeight === 0)
      problems.push(`figure ${i + 1} (${img.alt}) did not load`);
  });
  const beyond = (el, what) => {
    const r = el.getBoundingClientRect();
    if (r.width > limit || r.left < 0 || r.right > limit + 0.5)
      problems.push(`${what} spans ${Math.round(r.left)}..${Math.round(r.right)} px, ` +
                    `beyond the ${limit} px viewport`);
  };
  document.querySelectorAll('figure, img').forEach((el, i) =>
    beyond(el, `${el.tagName.toLowerCase()} #${i + 1}`));
  document.querySelectorAll('table').forEach((table, i) => {
    // a table wider than the page is fine in a box of its own that scrolls sideways
    const box = table.parentElement;
    const scrolls = ['auto', 'scroll'].includes(getComputedStyle(box).overflowX);
    if (table.getBoundingClientRect().width > box.clientWidth + 0.5 && !scrolls)
      problems.push(`table #${i + 1} is wider than its box without its own scroll`);
    beyond(scrolls ? box : table, `table #${i + 1}`);
  });
  // a word broken across lines: its text's line boxes (one per line it spans) on more than
  // one line; every word of a table, and every number of the running text. A number is
  // checked whole; a word between its hyphens (a line may end after "off-", as in print)
  const lines = (node, start, end) => {
    const range = document.createRange();
    range.setStart(node, start);
    range.setEnd(node, end);
    const tops = new Set([...range.getClientRects()].filter(r => r.width > 0)
                         .map(r => Math.round(r.top)));
    return tops.size;
  };
  const number = /^[+\-\u2212]?[(]?\d[\d.,]*(e[+-]?\d+)?[%)]?[.,;:]?$/;
  const words = (root, only) => {
    const walk = document.createTreeWalker(root, NodeFilter.SHOW_TEXT);
    for (let node = walk.nextNode(); node; node = walk.nextNode()) {
      for (const m of node.data.matchAll(/\S+/g)) {
        const whole = number.test(m[0]);
        if (only && !whole) continue;
        const parts = whole ? [[m[0], 0]] : [...m[0].matchAll(/[^-]+/g)].map(p => [p[0], p.index]);
        for (const [part, at] of parts)
          if (lines(node, m.index + at, m.index + at + part.length) > 1)
            problems.push(`"${part}" in a ${root.tagName.toLowerCase()} breaks across lines`);
      }
    }
  };
  document.querySelectorAll('th, td').forEach(cell => words(cell, null));
  document.querySelectorAll('p, li, figcaption, caption').forEach(el => words(el, number));
  if (doc.scrollWidth > limit)
    problems.push(`the page scrolls horizontally (${doc.scrollWidth} > ${limit} px)`);
  const links = [...document.querySelectorAll('nav.toc a')];
  if (links.length === 0) problems.push('no table of contents');
  const listed = new Set();
  for (const a of links) {
    const id = decodeURIComponent(a.getAttribute('href').replace(/^#/, ''));
    const target = document.getElementById(id);
    if (!target || !/^H[1-4]$/.test(target.tagName)) {
      problems.push(`contents link "${a.textContent}" -> #${id} is not a heading`);
      continue;
    }
    a.click();  // a fragment link: the browser navigates to it at once
    if (document.querySelector(':target') !== target)
      problems.push(`contents link "${a.textContent}" does not land on its heading`);
    listed.add(target);
  }
  document.querySelectorAll('h2, h3').forEach(h => {
    if (!listed.has(h)) problems.push(`heading "${h.textContent}" is not in the contents`);
  });
  return problems;
}"""


@pytest.fixture(scope="module")
def chromium_path():
    """Debian's chromium; the tests skip (before the reproduce run) when it or Playwright lacks."""
    pytest.importorskip("playwright.sync_api",
                        reason="playwright not installed (the test extra: pip install -e .[test])")
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        pytest.skip("no chromium executable (Debian package `chromium`; ./dev.sh installs it)")
    return path


@pytest.fixture(scope="module")
def browser(chromium_path):
    from playwright.sync_api import sync_playwright

    pw = sync_playwright().start()
    try:
        # Chromium's sandbox refuses to start as root, as in CI containers
        args = ["--no-sandbox"] if os.geteuid() == 0 else []
        launched = pw.chromium.launch(executable_path=chromium_path, args=args)
        yield launched
        launched.close()
    finally:
        pw.stop()


@pytest.fixture(scope="module")
def quick_report(chromium_path, quick_reproduction):
    """report.html of the session's quick reproduce (asked for once chromium is found)."""
    return quick_reproduction / "report.html"


def _links(page) -> list[tuple[str, str]]:
    """Each link of the page that leaves it: its text and its target, resolved."""
    return page.eval_on_selector_all(
        "a[href]:not([href^='#'])", "as => as.map(a => [a.textContent, a.href])")


def _dead(links) -> list[str]:
    """The links whose target is no file or folder on this machine."""
    dead = []
    for text, href in links:
        url = urllib.parse.urlsplit(href)
        target = Path(urllib.request.url2pathname(url.path))
        if url.scheme != "file" or not target.exists():
            dead.append(f'link "{text}" -> {href} resolves to no file')
    return dead


def _checked(page, width):
    """The problems of an open page laid out at ``width`` px (a resize lays it out anew)."""
    page.set_viewport_size({"width": width, "height": VIEWPORT["height"]})
    return page.evaluate(_CHECKS_JS) + _dead(_links(page))


def _problems(browser, page_path, width=VIEWPORT["width"]):
    page = browser.new_page(viewport={"width": width, "height": VIEWPORT["height"]})
    try:
        page.goto(page_path.resolve().as_uri(), wait_until="load")
        return _checked(page, width)
    finally:
        page.close()


@pytest.fixture(scope="module")
def quick_page(browser, quick_report):
    """The quick report open in one page for the module (loading its 2 MB of embedded
    figures is most of a check's time); each test lays it out at its own width."""
    page = browser.new_page(viewport=VIEWPORT)
    page.goto(quick_report.resolve().as_uri(), wait_until="load")
    yield page
    page.close()


@pytest.mark.parametrize("width", WIDTHS)
def test_the_report_fits_the_window_with_every_figure_and_a_working_contents(
        quick_page, quick_report, width):
    page = quick_report.read_text(encoding="utf-8")
    assert page.count("<img ") >= 10 and page.count("<table>") >= 10  # the checks see a lot
    assert _checked(quick_page, width) == []


def test_the_reports_files_and_docs_references_are_links_to_them(quick_page, quick_report):
    links = _links(quick_page)
    table1 = quick_page.eval_on_selector_all(
        "h2#table-1-tracking-without-perturbation-experiment-1 + div table thead th",
        "hs => hs.map(h => h.textContent)")
    assert _dead(links) == []
    folder = quick_report.parent
    files = {Path(urllib.parse.urlsplit(href).path).name for text, href in links
             if Path(urllib.parse.urlsplit(href).path).parent == folder.resolve()}
    # every file and folder the reproduction wrote beside the report is linked
    assert files == {p.name for p in folder.iterdir() if not p.name.startswith(".")}
    docs = {text: href for text, href in links if text.startswith("docs/")}
    assert "docs/experiments.md" in docs and "docs/sweep.md" in docs
    root = Path(__file__).resolve().parents[1]
    for text, href in docs.items():  # each to the project's page of that name
        assert Path(urllib.parse.urlsplit(href).path) == root / text, (text, href)
    # quick runs are tenfold shorter: no difference with the paper's is offered
    assert table1 == ["controller", "index", "X ours", "X paper", "Y ours", "Y paper"]


def _break_first_figure(page):
    return re.sub(r'src="data:image/png;base64,[^"]+"', 'src="data:image/png;base64,AAAA"',
                  page, count=1)


def _widen_first_table_out_of_its_box(page):
    return page.replace('<div class="table-box"><table>',
                        '<div><table style="min-width: 1500px">', 1)


def _let_cells_break_anywhere(page):
    # the old style: a cell's words split wherever the table's layout squeezes it
    return page.replace("</style>", "th, td { overflow-wrap: anywhere; }</style>", 1)


def _misdirect_first_file_link(page):
    return page.replace('<a href="analysis.md">', '<a href="no-such-file.md">', 1)


def _misdirect_first_contents_link(page):
    return page.replace('<a href="#', '<a href="#nowhere-', 1)


def _drop_first_heading_id(page):
    return re.sub(r'<h2 id="[^"]+">', "<h2>", page, count=1)


@pytest.mark.parametrize("plant, expected", [
    (_break_first_figure, [r"^figure 1 .* did not load$"]),
    (_widen_first_table_out_of_its_box, [r"^table #\d+ is wider than its box without",
                                         r"^table #\d+ spans .* beyond the 800 px viewport$",
                                         r"^the page scrolls horizontally"]),
    (_let_cells_break_anywhere, [r'^"[^"]+" in a th breaks across lines$',
                                 r'^"\d[^"]*" in a td breaks across lines$']),
    (_misdirect_first_file_link, [r'^link "analysis.md" -> .*no-such-file.md resolves to no']),
    (_misdirect_first_contents_link, [r"-> #nowhere-.* is not a heading$"]),
    (_drop_first_heading_id, [r"^heading .* is not in the contents$"]),
], ids=["broken-figure", "table-out-of-its-box", "words-broken-in-cells", "dead-file-link",
        "toc-link-to-nowhere", "heading-without-anchor"])
def test_a_planted_defect_is_caught(browser, quick_report, tmp_path, plant, expected):
    # the copy sits beside the report, so that its links to the files resolve as the report's
    copy = quick_report.parent / f"planted-{plant.__name__}.html"
    copy.write_text(plant(quick_report.read_text(encoding="utf-8")), encoding="utf-8")
    assert copy.read_text(encoding="utf-8") != quick_report.read_text(encoding="utf-8")
    try:
        problems = _problems(browser, copy, WIDTHS[0])
    finally:
        copy.unlink()
    for pattern in expected:
        assert any(re.search(pattern, p) for p in problems), (pattern, problems)


def test_headings_get_unique_ids_and_the_contents_follows_the_title():
    blocks = [Heading("Report", 1), Heading("PD"), Text("a"), Heading("Sweep: `pd` **x**", 3),
              Heading("PD"), Heading("PD 2"), Table(("a",), (("1",),))]
    page = to_html(blocks, "t")
    ids = re.findall(r'<h\d id="([^"]+)">', page)
    assert ids == ["report", "pd", "sweep-pd-x", "pd-2", "pd-2-2"]
    nav = re.search(r'<nav class="toc">.*?</nav>', page).group(0)
    assert re.findall(r'href="#([^"]+)"', nav) == ids[1:]  # the title is not listed
    assert page.index("</h1>") < page.index("<nav") < page.index('<h2 id="pd">')


def test_a_page_without_a_title_opens_with_its_contents_and_none_without_sections():
    page = to_html([Heading("Only"), Text("x")], "t")
    assert page.index("<body>") < page.index("<nav") < page.index('<h2 id="only">')
    assert "<nav" not in to_html([Heading("Title", 1), Text("x")], "t")


def test_a_long_unbroken_cell_and_a_wide_figure_still_fit(browser, tmp_path):
    # the style's doing, not the report's luck: content wider than the window is shrunk
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(30, 2), dpi=100)  # 3000 px wide
    ax.plot([0, 1], [0, 1])
    fig.savefig(tmp_path / "wide.png")
    plt.close(fig)
    long_cell = "`" + "x" * 400 + "`"
    blocks = [Heading("T", 1), Heading("Wide things"), Text("y" * 400),
              Table(("name", "value"), ((long_cell, "1"), ("b", "z" * 300))),
              Figure(tmp_path / "wide.png", "wide")]
    page = tmp_path / "wide.html"
    page.write_text(to_html(blocks, "t"), encoding="utf-8")
    assert _problems(browser, page) == []


TUNE_SPEC = """
name = "two laws"
controllers = ["pd", "smcd"]
budget = 4
seed = 1
batch = 4
quick = true
sampler = "nsga2"
[constraints]
fp_tolerated = 20.0
[gains.pd.kp]
low = 10.0
high = 400.0
scale = "log"
[gains.smcd.delta]
low = 0.5
high = 10.0
"""


def test_the_tuning_report_opens_with_its_table_figure_and_contents(browser, tmp_path):
    from scara_cosim.app.cli import main

    spec = tmp_path / "spec.toml"
    spec.write_text(TUNE_SPEC, encoding="utf-8")
    assert main(["tune", str(spec), "--out", str(tmp_path / "out"), "--quiet",
                 "--workers", "1"]) == 0
    report = tmp_path / "out" / "report.html"
    assert _problems(browser, report) == []
    page = browser.new_page(viewport=VIEWPORT)
    try:
        page.goto(report.resolve().as_uri(), wait_until="load")
        rows = page.eval_on_selector_all(
            "table tbody tr", "rows => rows.map(r => [...r.cells].map(c => c.textContent))")
        heads = page.eval_on_selector_all("table thead th", "hs => hs.map(h => h.textContent)")
        figures = page.eval_on_selector_all("img", "imgs => imgs.map(i => i.naturalWidth)")
        toc = page.eval_on_selector_all("nav.toc a", "as => as.map(a => a.textContent)")
    finally:
        page.close()
    assert heads[:3] == ["controller", "gains from", "gains"] and "tolerated FP" in heads
    assert [r[:2] for r in rows] == [["pd", "paper"], ["pd", "tuned"], ["smcd", "paper"],
                                     ["smcd", "tuned"]]
    assert len(figures) == 1 and figures[0] > 500     # the Pareto figure, decoded
    assert toc == ["The paper's gains against the tuned ones", "Rerun the best",
                   "Tracking against robustness"]


# Where an arm animation is: its frame and time, and the first panel's drawn arm.
_ANIMATION_STATE_JS = """(fig) => ({frame: +fig.dataset.frame, time: +fig.dataset.time,
  arm: fig.querySelector('svg.arm-plane polyline:nth-of-type(3)').getAttribute('points'),
  panels: fig.querySelectorAll('.arm-panel').length,
  width: fig.getBoundingClientRect().width})"""


def _animation_over_a_second(browser, page_path, width):
    """The animation's state when it came into view and a second later, and every URL the
    page asked for and every script error."""
    page = browser.new_page(viewport={"width": width, "height": 800})
    asked, errors = [], []
    page.on("request", lambda r: asked.append(r.url))
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        page.goto(page_path.resolve().as_uri(), wait_until="load")
        figure = page.locator("figure.arm-animation")
        figure.scroll_into_view_if_needed()
        before = figure.evaluate(_ANIMATION_STATE_JS)
        page.wait_for_timeout(1000)
        after = figure.evaluate(_ANIMATION_STATE_JS)
    finally:
        page.close()
    return before, after, asked, errors


def _assert_plays(before, after, asked, errors, page_path):
    assert errors == []
    assert asked == [page_path.resolve().as_uri()]  # nothing fetched beside the page
    # 20 fps: some 20 frames a second (a loaded machine draws fewer), and the arm moved
    assert after["frame"] - before["frame"] >= 5 and after["time"] > before["time"]
    assert after["arm"] != before["arm"] and before["panels"] == 4


def test_the_arm_animation_page_plays_on_its_own(browser, quick_report):
    page_path = quick_report.parent / "arm_animation.html"
    _assert_plays(*_animation_over_a_second(browser, page_path, 1280), page_path)


@pytest.mark.parametrize("width", [800, 1280, 1920])
def test_the_reports_arm_animation_plays_at_each_width(browser, quick_report, width):
    before, after, asked, errors = _animation_over_a_second(browser, quick_report, width)
    _assert_plays(before, after, asked, errors, quick_report)
    assert before["width"] <= width  # within the page, its four panels side by side
