"""The docs' prose numbers and key lists are the code's, and their generated tables current (a planted mismatch fails)."""

import subprocess
import sys

import pytest

from tools.docs_facts import ROOT, check_facts, check_regions, pages, write_regions


@pytest.fixture(scope="module")
def texts():
    return pages()


def test_every_fact_the_docs_state_is_the_codes(texts):
    assert check_facts(texts) == []


def test_every_generated_region_is_current(texts):
    assert check_regions(texts) == []


@pytest.mark.parametrize("page, old, new, expected", [
    ("docs/cli.md", "0.447 m from", "0.45 m from",
     "docs/cli.md:{line}: the start pose's distance from the flower is 0.45 in the docs, 0.447 "
     "in the code"),
    ("docs/api.md", "Experiment 1 is 130 s", "Experiment 1 is 120 s",
     "experiment 1's length is 120 in the docs, 130 in the code"),
    ("docs/cli.md", "within 2 cm", "within 3 cm", "the uncertainty study's success is 3"),
    ("docs/cli.md", "a plain line every 5 s", "a plain line every 6 s",
     "docs/cli.md:{line}: the progress line's interval is 6 in the docs, 5 in the code"),
    ("docs/api.md", "Without `points` it\nuses 24 points", "Without `points` it\nuses 48 points",
     "the default linearisation points is 48 in the docs, 24 in the code"),
])
def test_a_planted_mismatch_is_named(texts, page, old, new, expected):
    assert texts[page].count(old) == 1, f"{page} no longer has {old!r} once"
    expected = expected.format(line=texts[page][:texts[page].index(old)].count("\n") + 1)
    planted = {**texts, page: texts[page].replace(old, new)}
    problems = check_facts(planted)
    assert len(problems) == 1 and expected in problems[0], problems


def test_a_stale_or_unknown_region_is_named(texts):
    stale = {**texts, "docs/api.md": texts["docs/api.md"].replace("| `pd` | `PD` | `kp`, `kv` |\n",
                                                                  "")}
    problems = check_regions(stale)
    assert len(problems) == 1 and "region 'controllers' is stale" in problems[0], problems
    bogus = "<!-- begin bogus -->\nx\n<!-- end bogus -->\n"
    unknown = {**texts, "docs/model.md": texts["docs/model.md"] + bogus}
    assert [p for p in check_regions(unknown) if "unknown region 'bogus'" in p] != []
    keys = texts["docs/result-files.md"].replace("<!-- begin study-keys -->`pd`, ",
                                                 "<!-- begin study-keys -->")
    problems = check_regions({**texts, "docs/result-files.md": keys})
    assert len(problems) == 1 and "region 'study-keys' is stale" in problems[0], problems


def test_write_regions_restores_a_stale_table(tmp_path):
    (tmp_path / "docs").mkdir()
    api = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    (tmp_path / "docs" / "api.md").write_text(api.replace("| `pd` | `PD` | `kp`, `kv` |\n", ""))
    assert write_regions(tmp_path) == [tmp_path / "docs" / "api.md"]
    assert (tmp_path / "docs" / "api.md").read_text(encoding="utf-8") == api


def test_the_script_exits_0_on_the_docs():
    done = subprocess.run([sys.executable, str(ROOT / "tools" / "docs_facts.py")],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
