"""The ``scara-cosim analyse`` command: its files, and bad input named in the error."""

import json

import pytest

from scara_cosim.analysis.settings import DIFFERENCE_STEP, QUICK_SIZES, RICHARDSON
from scara_cosim.app.cli import main


@pytest.fixture(scope="module")
def analysed(tmp_path_factory):
    """The output folder of one quick ``analyse`` of PD and ID at two sample times, shared by
    the tests that read its files (each analysis costs seconds of expm and check runs)."""
    out = tmp_path_factory.mktemp("analyse")
    assert main(["analyse", "--out", str(out), "--quick", "--controllers", "pd,id",
                 "--dt", "0.001,0.0005", "--quiet"]) == 0
    return out


def test_analyse_writes_poles_maps_and_markdown(analysed):
    for name in ("poles.json", "pole_map.png", "pole_migration.png", "max_real_vs_fp.png",
                 "analysis.md"):
        assert (analysed / name).is_file(), name
    data = json.loads((analysed / "poles.json").read_text())
    assert list(data["nominal"]) == ["pd", "id"]
    # ID with the exact model: the poles of s^2 + 10 s + 40 (closed form -5 +- sqrt(15) j)
    least = data["nominal"]["id"]["least_damped"]["pole"]
    assert least[0] == pytest.approx(-5.0, abs=1e-6)
    assert abs(least[1]) == pytest.approx(15 ** 0.5, abs=1e-6)
    assert "## Linear analysis" in (analysed / "analysis.md").read_text()
    # the settings are those the poles were computed with
    assert data["settings"] == {"quick": True, **QUICK_SIZES, "eps": DIFFERENCE_STEP,
                                "richardson": RICHARDSON}
    assert len(data["points_t"]) == QUICK_SIZES["n_points"]


@pytest.mark.parametrize("argv,fragment", [
    (["--controllers", "pd,nope"], "nope"),
    (["--robustness", "/nonexistent/robustness.json"], "/nonexistent/robustness.json"),
])
def test_analyse_bad_input_names_the_value(tmp_path, capsys, argv, fragment):
    with pytest.raises(SystemExit) as info:
        main(["analyse", "--out", str(tmp_path), "--quick", *argv])
    assert info.value.code == 2
    assert fragment in capsys.readouterr().err


def test_analyse_dt_selects_the_sample_times_of_the_sampled_loops(analysed):
    data = json.loads((analysed / "sampled.json").read_text())
    assert data["dts"] == [0.001, 0.0005]
    at = data["nominal"]["id"]["at"]
    assert [a["dt"] for a in at] == [0.001, 0.0005]
    # the same loop sampled twice as fast is closer to the continuous one: |z| nearer 1
    assert 0.0 < 1.0 - at[1]["radius"] < 1.0 - at[0]["radius"]
    for name in ("sampled_radius_vs_dt.png", "margins_vs_fp.png", "joint_loop.png"):
        assert (analysed / name).is_file(), name
    assert "## Margins and the sample time" in (analysed / "analysis.md").read_text()


@pytest.mark.parametrize("value, message", [
    ("0.001,abc", "--dt 'abc' is not a number"),
    ("0.001,-1", "--dt '-1' must be a finite number > 0"),
    ("nan", "--dt 'nan' must be a finite number > 0"),
])
def test_analyse_dt_names_a_bad_sample_time(tmp_path, capsys, value, message):
    with pytest.raises(SystemExit) as info:
        main(["analyse", "--out", str(tmp_path), "--quick", "--dt", value])
    assert info.value.code == 2
    assert f"argument --dt: {message}" in capsys.readouterr().err
    assert not (tmp_path / "sampled.json").exists()


@pytest.mark.parametrize("dts", [(), (0.001, -1.0), (float("inf"),)])
def test_run_analysis_names_bad_sample_times_before_any_work(tmp_path, dts):
    from scara_cosim.analysis import run_analysis

    with pytest.raises(ValueError, match=r"sample times \[.*\] must be one or more finite "
                                         r"values > 0"):
        run_analysis(tmp_path / "out", quick=True, controllers=("pd",), dts=dts)
    assert not (tmp_path / "out").exists()
