"""docs/result-files.md stays true: every file, JSON key and CSV column reproduce writes is listed, and nothing else."""

import json
import re
from pathlib import Path

import pytest

from scara_cosim.app.cli import main
from scara_cosim.study.paper import PAPER_CONTROLLERS
from scara_cosim.study.specs import study_specs

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "result-files.md"
#: The study's controllers: the files are checked on the session's quick reproduction
#: (conftest's quick_reproduction), which runs every one of them with their default gains.
KEYS = tuple(spec.key for spec in study_specs())


def _section(name: str) -> list[tuple[list[str], str]]:
    """Rows of the table between ``<!-- name:begin -->`` and ``<!-- name:end -->``.

    Each row gives the backticked names of its first cell and the text of its second.
    """
    text = PAGE.read_text(encoding="utf-8")
    found = re.search(rf"<!-- {name}:begin -->\n(.*?)<!-- {name}:end -->", text, re.S)
    assert found, f"docs/result-files.md lost its {name} markers"
    rows = []
    for line in found.group(1).splitlines()[2:]:  # skip the header and the rule
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        rows.append((re.findall(r"`([^`]+)`", cells[0]), cells[1]))
    return rows


def _names(name: str) -> list[str]:
    return [n for names, _ in _section(name) for n in names]


def _only_sometimes(name: str) -> set[str]:
    """Names whose meaning starts with "only when": written only in some runs."""
    return {n for names, meaning in _section(name) if meaning.startswith("only when")
            for n in names}


@pytest.fixture(scope="module")
def out(quick_reproduction):
    return quick_reproduction


def _load(out: Path, name: str) -> dict:
    return json.loads((out / name).read_text(encoding="utf-8"))


def test_every_file_written_is_listed_and_every_listed_file_is_written(out):
    per_key = re.compile(r"^(experiment[12])_(.+)\.csv$")
    written = set()
    for path in out.iterdir():
        m = per_key.match(path.name)
        written.add(f"{m.group(1)}_<key>.csv" if m and m.group(2) in KEYS else path.name)
    assert written == set(_names("files"))
    for n in (1, 2):
        assert {p.name for p in out.glob(f"experiment{n}_*.csv")} == {
            f"experiment{n}_{k}.csv" for k in KEYS}


def test_run_result_keys_are_the_listed_ones(out):
    listed = set(_names("run"))
    entries = [*_load(out, "table1.json").values(), *_load(out, "experiment2.json").values()]
    extra = set(_names("probes"))
    entries += [{k: v for k, v in e.items() if k not in extra}
                for e in _load(out, "probes.json").values()]
    written = set().union(*(e.keys() for e in entries))
    assert written <= listed, f"not in docs/result-files.md: {sorted(written - listed)}"
    assert listed - written <= _only_sometimes("run"), sorted(listed - written)


def test_probe_entries_add_the_listed_keys(out):
    probes = _load(out, "probes.json")
    assert set(probes) == {"pd-c21-skew", "pd-start-on-path", "pdg-smooth-friction"}
    run_keys = set(_names("run"))
    for key, entry in probes.items():
        assert set(entry) - run_keys == set(_names("probes")), key


def test_csv_columns_are_the_listed_ones_in_order(out):
    for path in sorted(out.glob("experiment*_*.csv")):
        header = path.read_text(encoding="utf-8").splitlines()[0].split(",")
        assert header == _names("csv"), path.name


def test_robustness_keys_are_the_listed_ones(out):
    for key, entry in _load(out, "robustness.json").items():
        assert set(entry) == set(_names("robustness")), key


def test_poles_keys_are_the_listed_ones(out):
    assert set(_load(out, "poles.json")) == set(_names("poles"))


def test_sampled_keys_are_the_listed_ones(out):
    data = _load(out, "sampled.json")
    assert set(data) == set(_names("sampled"))
    row = data["limit_table"][0]
    listed = next(meaning for names, meaning in _section("sampled") if names == ["limit_table"])
    assert all(f"`{k}`" in listed for k in row if k != "controller"), sorted(row)
    run = data["checks"][KEYS[0]]["dt"]["runs"][0]
    checks = next(meaning for names, meaning in _section("sampled") if names == ["checks"])
    assert all(f"`{k}`" in checks for k in run), sorted(run)


def _listed_and_sometimes(section: str) -> tuple[set[str], set[str]]:
    """Listed names without placeholders (``<parameter>``), and those written only sometimes."""
    listed = {n for n in _names(section) if not n.startswith("<")}
    return listed, _only_sometimes(section) & listed


def _check(written: set[str], section: str) -> None:
    listed, sometimes = _listed_and_sometimes(section)
    assert written <= listed, f"not in docs/result-files.md ({section}): {sorted(written - listed)}"
    assert listed - written <= sometimes, sorted(listed - written - sometimes)


def test_the_uncertainty_sweep_folder_is_the_listed_one(out):
    folder = out / "uncertainty"
    _check({p.name for p in folder.iterdir()}, "sweep-files")
    assert all(p.suffix == ".parquet" for p in (folder / "runs").iterdir())


def test_sweep_columns_manifest_and_summary_keys_are_the_listed_ones(out):
    import pandas as pd

    folder = out / "uncertainty"
    manifest = _load(folder, "sweep.json")
    parameters = {u["name"] for u in manifest["spec"]["uncertain"]}
    columns = list(pd.read_parquet(folder / "runs").columns)
    assert set(columns) == set(manifest["columns"])
    _check(set(columns) - parameters, "sweep-columns")
    _check(set(manifest), "sweep-manifest")
    summary = _load(folder, "summary.json")
    _check(set(summary), "sweep-summary")
    assert [c["key"] for c in summary["controllers"]] == manifest["spec"]["controllers"]
    assert set(manifest["spec"]["controllers"]) <= set(KEYS)
    for entry in summary["controllers"]:
        _check(set(entry), "sweep-controller")


def test_forensics_keys_are_the_listed_ones(out):
    data = _load(out, "forensics.json")
    assert set(data) == set(_names("forensics"))
    assert {h["row"] for h in data["hypotheses"]} == set(KEYS) & set(PAPER_CONTROLLERS)
    for h in data["hypotheses"]:
        assert set(h) == set(_names("hypothesis")), h["name"]


def test_tune_json_keys_are_the_listed_ones(tmp_path):
    """A two-objective study with every constraint, so that every key has a value."""
    spec = tmp_path / "spec.toml"
    spec.write_text("""
name = "keys"
controllers = ["pd"]
budget = 2
seed = 1
quick = true
sampler = "nsga2"
[constraints]
fp_tolerated = 20.0
tau = [30.0, 15.0]
success = { spec = "uncertainty", p = 0.5 }
[gains.pd.kp]
low = 10.0
high = 100.0
""", encoding="utf-8")
    assert main(["tune", str(spec), "--out", str(tmp_path / "out"), "--quiet",
                 "--workers", "1"]) == 0
    data = _load(tmp_path / "out", "tune.json")
    assert set(data) == set(_names("tune"))
    entry = data["controllers"]["pd"]
    assert set(entry) == set(_names("tune-controller"))
    assert {k for t in entry["trials"] for k in t} == set(_names("tune-trial"))
    listed = dict((names[0], meaning) for names, meaning in _section("tune-controller"))
    for key in ("best", "paper"):
        named = set(re.findall(r"`([^`]+)`", listed[key]))
        assert entry[key] is not None and set(entry[key]) <= named, (key, entry[key])
