"""``scara-cosim compare`` as a user runs it: the paper's gains against mine, yesterday's reproduction against today's, bad input."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from scara_cosim.app.cli import main

__all__ = []

ROOT = Path(__file__).resolve().parent.parent


def _compare(*args, cwd=None):
    """``scara-cosim compare ARGS`` in a process of its own: (exit code, stdout, stderr)."""
    env = dict(os.environ, MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    done = subprocess.run([sys.executable, "-m", "scara_cosim.app.cli", "compare",
                           *map(str, args)], capture_output=True, text=True, env=env,
                          timeout=120, cwd=cwd)
    return done.returncode, done.stdout, done.stderr


def _entry(compared, group, key, index):
    [row] = [r for r in compared[group] if r["key"] == key and r["index"] == index]
    return row


def test_the_papers_gains_against_mine(tmp_path, capsys):
    paper, mine, page = tmp_path / "paper", tmp_path / "mine", tmp_path / "page"
    base = ["experiment", "1", "--quick", "--workers", "1", "--quiet"]
    assert main([*base, "--controllers", "pd,id", "--out", str(paper)]) == 0
    assert main([*base, "--controllers", "pd", "--gain", "pd:kp=60", "--out", str(mine)]) == 0
    capsys.readouterr()
    a = json.loads((paper / "table1.json").read_text())["pd"]
    b = json.loads((mine / "table1.json").read_text())["pd"]
    expected = 100.0 * (b["ise"]["x"] - a["ise"]["x"]) / a["ise"]["x"]
    assert expected < -1.0  # a stiffer PD tracks better: the comparison has a difference to show

    code, out, err = _compare(paper, mine)  # the table, in the terminal
    assert (code, err) == (0, "")
    [line] = [ln for ln in out.splitlines() if ln.split()[2:5] == ["pd", "ISE", "x"]]
    assert line.split()[-2:] == [f"{expected:+.1f}", "%"]
    assert "experiment 1: pd: gains: A kp = (40, 40), kv = (10, 10); B kp = (60, 60)" in out
    assert "experiment 1: only in A: id" in out

    assert main(["compare", str(paper), str(mine), "--out", str(page)]) == 0
    assert capsys.readouterr().out == (f"wrote {page / 'compare.html'} (17 values compared), "
                                       "compare.md, compare.json\n")
    data = json.loads((page / "compare.json").read_text())
    assert _entry(data["compared"], "experiment 1", "pd", "ISE x")["difference_percent"] == (
        pytest.approx(expected, rel=1e-12))
    assert data["only_in_a"] == {"experiment 1": ["id"]} and data["only_in_b"] == {}
    assert data["runs"]["experiment 1"]["pd"]["b"]["gains"]["kp"] == [60.0, 60.0]
    assert data["runs"]["experiment 1"]["id"]["b"] is None
    html = (page / "compare.html").read_text()
    assert html.count('src="data:image/png;base64,') == 2  # errors and paths, overlaid
    assert "Only in A: <code>id</code>" in html
    assert (page / "compare_errors_experiment1.png").exists()
    assert "![experiment 1: x and y errors of A and B](compare_errors_experiment1.png)" in (
        page / "compare.md").read_text()


def test_yesterdays_reproduction_against_todays(quick_reproduction, tmp_path, capsys):
    """Against itself every difference is 0; against a copy with one number changed, that
    one number moves by the % it was changed and no other does."""
    code, out, err = _compare(quick_reproduction, quick_reproduction)  # in the terminal
    assert (code, err) == (0, "")
    percents = [ln.split()[-2] for ln in out.splitlines()[1:] if ln.endswith("%")]
    assert percents and set(percents) <= {"+0.0", "-0.0"}

    # Yesterday's copy: its JSON files without the logs (no figure is drawn: the other
    # test's), one number changed, and, as before result files recorded them, no gains.
    yesterday, today = tmp_path / "yesterday", quick_reproduction
    shutil.copytree(today, yesterday, ignore=shutil.ignore_patterns("*.png", "*.csv"))
    table1 = json.loads((yesterday / "table1.json").read_text())
    now = table1["smcd"]["itse"]["y"]
    table1["smcd"]["itse"]["y"] = then = now * 1.37
    for entry in table1.values():
        del entry["gains"]
    (yesterday / "table1.json").write_text(json.dumps(table1))
    assert main(["compare", str(yesterday), str(today)]) == 0
    out = capsys.readouterr().out
    assert "gains:" not in out  # no gains recorded is no difference in gains
    assert main(["compare", str(yesterday), str(today), "--out", str(tmp_path / "page")]) == 0
    data = json.loads((tmp_path / "page" / "compare.json").read_text())
    changed = [(g, r["key"], r["index"]) for g, rows in data["compared"].items() for r in rows
               if r["difference_percent"] not in (0.0, None)]
    assert changed == [("experiment 1", "smcd", "ITSE y")]
    row = _entry(data["compared"], "experiment 1", "smcd", "ITSE y")
    assert row["difference_percent"] == pytest.approx(100.0 * (now - then) / then)
    assert f"{row['difference_percent']:+.1f} %" in out
    assert {"experiment 1", "experiment 2", "probe", "FP search", "linear analysis",
            "sweep"} <= set(data["compared"])


def test_bad_input_is_one_line(tmp_path, capsys, tuned_reproduction):
    code, out, err = _compare(tmp_path / "missing", tmp_path)
    assert code == 1 and err == f"scara-cosim: {tmp_path / 'missing'}: no such file or folder\n"
    note = tmp_path / "note.json"
    note.write_text('{"hello": 1}')
    empty = tmp_path / "empty"
    empty.mkdir()
    for a, b, says in ((note, note, f"{note}: not a result file"),
                       (empty, note, f"{empty}: no result of scara-cosim here"),
                       (tuned_reproduction.tuned, tuned_reproduction.out,
                        "nothing to compare: ")):
        assert main(["compare", str(a), str(b)]) == 1
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and says in err, err
    with pytest.raises(SystemExit) as usage:
        main(["compare", str(empty)])
    assert usage.value.code == 2
