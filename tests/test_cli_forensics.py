"""The forensics sub-command: bad --rows values are named, a quick run writes forensics.json."""

import json

import pytest

from scara_cosim.app.cli import main


@pytest.mark.parametrize("rows, bad", [("pd,lqr", "lqr"), ("smc", "smc"), ("PD", "PD"),
                                       ("pd,,id,xx", "xx")])
def test_bad_rows_exit_2_naming_the_value_and_the_accepted_ones(capsys, tmp_path, rows, bad):
    with pytest.raises(SystemExit) as info:
        main(["forensics", "--out", str(tmp_path), "--rows", rows])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert f"argument --rows: row '{bad}' is not one of id, pd, pdg, smcd" in err, err
    assert not (tmp_path / "forensics.json").exists()


def test_no_rows_exit_2(capsys, tmp_path):
    with pytest.raises(SystemExit) as info:
        main(["forensics", "--out", str(tmp_path), "--rows", ","])
    assert info.value.code == 2 and "no rows given" in capsys.readouterr().err


def test_bad_workers_exit_2(capsys, tmp_path):
    with pytest.raises(SystemExit) as info:
        main(["forensics", "--out", str(tmp_path), "--workers", "0"])
    assert info.value.code == 2 and "--workers" in capsys.readouterr().err


def test_quick_forensics_of_one_row_writes_its_files(capsys, tmp_path):
    assert main(["forensics", "--out", str(tmp_path), "--quick", "--rows", "pdg",
                 "--workers", "1"]) == 0
    data = json.loads((tmp_path / "forensics.json").read_text())
    assert {h["row"] for h in data["hypotheses"]} == {"pdg"}
    assert set(data["rows"]) == {"pdg"} and data["setting"]["quick"]
    assert (tmp_path / "forensics_residuals.png").read_bytes()[:4] == b"\x89PNG"
    for part in ("as_printed", "best"):
        scans = data["thresholds"][part]["scans"]
        assert set(scans) == {"pdg"} and scans["pdg"]["fp"][0] == 1.0
    out = capsys.readouterr()
    assert out.out.startswith("PD+G: ")  # the row's sentence


def test_two_workers_on_the_engine_give_the_same_forensics_as_one(tmp_path):
    """The runs go to a local Dask cluster; every number is as in this process."""
    one, two = tmp_path / "one", tmp_path / "two"
    for folder, workers in ((one, "1"), (two, "2")):
        assert main(["forensics", "--out", str(folder), "--quick", "--rows", "pdg",
                     "--workers", workers, "--quiet"]) == 0
    a, b = (json.loads((f / "forensics.json").read_text()) for f in (one, two))
    assert a["hypotheses"] == b["hypotheses"] and a["thresholds"] == b["thresholds"]
