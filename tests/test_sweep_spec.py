"""Sweep specs: every bad key and value is refused with its message before a run; hashing; sampling."""

from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from scara_cosim.app.cli import main
from scara_cosim.sweep.plan import columns, plan_runs
from scara_cosim.sweep.sampling import draw_factor, noise_table
from scara_cosim.sweep.spec import SpecError, parse_spec

BASE = """
name = "base"
controllers = ["pd", "id"]
samples = 4
seed = 7
t_end = 2.0
"""

UNIFORM = '[uncertain.fc1]\ndistribution = "uniform"\nlow = 0.8\nhigh = 1.2\n'

# (case, spec text, fragments the message must contain)
BAD = [
    ("unknown top key", BASE + "sample = 3\n", ["unknown key 'sample'", "the top level",
                                                "accepted:", "samples"]),
    ("missing name", BASE.replace('name = "base"', ""), ["needs name"]),
    ("empty name", BASE.replace('"base"', '" "'), ["name = ' '"]),
    ("unknown controller", BASE.replace('"id"', '"lqr"'), ["'lqr'", "accepted:", "pd",
                                                           "smcd-designed"]),
    ("no controllers", BASE.replace('["pd", "id"]', "[]"), ["controllers = []"]),
    ("controller twice", BASE.replace('"id"', '"pd"'), ["lists a key twice"]),
    ("samples zero", BASE.replace("samples = 4", "samples = 0"), ["samples = 0", ">= 1"]),
    ("samples float", BASE.replace("samples = 4", "samples = 2.5"), ["samples = 2.5",
                                                                     "not an integer"]),
    ("seed negative", BASE.replace("seed = 7", "seed = -1"), ["seed = -1", ">= 0"]),
    ("t_end text", BASE.replace("t_end = 2.0", 't_end = "long"'), ["t_end = 'long'",
                                                                  "not a number"]),
    ("t_end zero", BASE.replace("t_end = 2.0", "t_end = 0.0"), ["t_end = 0.0", "> 0"]),
    ("dt not dividing", BASE + "dt = 0.0007\n", ["dt = 0.0007", "does not divide"]),
    ("dt twice", BASE + "dt = 0.001\n[grid]\ndt = [0.001]\n", ["give one of them"]),
    ("grid dt empty", BASE + "[grid]\ndt = []\n", ["grid.dt = []"]),
    ("grid dt twice", BASE + "[grid]\ndt = [0.001, 0.001]\n", ["lists a step twice"]),
    ("grid unknown key", BASE + "[grid]\nkp = [1.0]\n", ["unknown key 'kp' in [grid]",
                                                       "accepted: dt, gains"]),
    ("grid gains key", BASE + "[grid.gains.smcd]\nlp = [1.0]\n",
     ["unknown key 'smcd' in [grid.gains]", "accepted: id, pd"]),
    ("grid gain name", BASE + "[grid.gains.pd]\nkq = [1.0]\n", ["grid.gains.pd.kq", "kq"]),
    ("grid gain value", BASE + "[grid.gains.pd]\nkp = [10.0, -1.0]\n",
     ["grid.gains.pd.kp", "-1.0"]),
    ("grid gain not list", BASE + "[grid.gains.pd]\nkp = 3.0\n", ["grid.gains.pd.kp = 3.0"]),
    ("gain fixed and gridded", BASE + "[gains.pd]\nkp = 50.0\n[grid.gains.pd]\nkp = [1.0]\n",
     ["also fixed in [gains.pd]"]),
    ("fixed gain name", BASE + "[gains.pd]\nkq = 50.0\n", ["[gains.pd]", "kq"]),
    ("fixed gain key", BASE + "[gains.pdg]\nkp = 50.0\n", ["unknown key 'pdg' in [gains]"]),
    ("fixed gain triple", BASE + "[gains.pd]\nkp = [1.0, 2.0, 3.0]\n",
     ["gains.pd.kp", "one number or two"]),
    ("unknown parameter", BASE + UNIFORM.replace("fc1", "fc3"),
     ["unknown FMU parameter 'fc3'", "accepted:", "fc1", "M22_0"]),
    ("output as parameter", BASE + UNIFORM.replace("fc1", "q1"),
     ["unknown FMU parameter 'q1'"]),
    ("unknown distribution", BASE + UNIFORM.replace('"uniform"', '"beta"'),
     ["unknown distribution 'beta'", "[uncertain.fc1]", "uniform, normal, lognormal, choice"]),
    ("no distribution", BASE + '[uncertain.fc1]\nlow = 0.8\n', ["unknown distribution None"]),
    ("uniform missing high", BASE + UNIFORM.replace("high = 1.2\n", ""), ["needs high"]),
    ("uniform unknown key", BASE + UNIFORM + "mean = 1.0\n",
     ["unknown key 'mean' in [uncertain.fc1] (uniform)", "accepted: distribution, high, low"]),
    ("uniform reversed", BASE + UNIFORM.replace("high = 1.2", "high = 0.5"),
     ["low = 0.8", "must be < high = 0.5"]),
    ("normal std zero", BASE + '[uncertain.fc1]\ndistribution = "normal"\nmean = 1.0\n'
     "std = 0.0\n", ["std = 0.0", "> 0"]),
    ("lognormal unknown", BASE + '[uncertain.fc1]\ndistribution = "lognormal"\nsigma = 0.1\n'
     "median = 1.0\n", ["unknown key 'median'", "accepted: distribution, mu, sigma"]),
    ("choice empty", BASE + '[uncertain.fc1]\ndistribution = "choice"\nvalues = []\n',
     ["values = []"]),
    ("choice text", BASE + '[uncertain.fc1]\ndistribution = "choice"\nvalues = [1.0, "a"]\n',
     ["values[1]", "'a'"]),
    ("below the FMU minimum", BASE + UNIFORM.replace("0.8", "-0.5"),
     ["[uncertain.fc1]: the distribution reaches fc1=-0.5128", "below its minimum 0"]),
    ("at the FMU bound", BASE + UNIFORM.replace("fc1", "l1").replace("0.8", "0.0"),
     ["reaches l1=0", "must stay above 0"]),
    ("nominal zero", BASE + UNIFORM.replace("fc1", "t_perturb"),
     ["nominal value of t_perturb is 0.0"]),
    ("FP twice", BASE + "[perturbation]\nfp = 20.0\nt_perturb = 1.0\n"
     + UNIFORM.replace("fc1", "FP"), ["FP is both uncertain and set by [perturbation]"]),
    ("perturbation incomplete", BASE + "[perturbation]\nfp = 20.0\n", ["needs t_perturb"]),
    ("perturbation late", BASE + "[perturbation]\nfp = 20.0\nt_perturb = 2.0\n",
     ["perturbation.t_perturb = 2.0", "must be < 2"]),
    ("perturbation key", BASE + "[perturbation]\nFP = 20.0\nt_perturb = 1.0\n",
     ["unknown key 'FP' in [perturbation]", "accepted: fp, t_perturb"]),
    ("fp zero", BASE + "[perturbation]\nfp = 0\nt_perturb = 1.0\n", ["perturbation.fp = 0"]),
    ("noise key", BASE + "[noise]\nx = 1e-3\n", ["unknown key 'x' in [noise]",
                                                 "accepted: q, qd"]),
    ("noise negative", BASE + "[noise]\nq = -1e-3\n", ["noise.q = -0.001", ">= 0"]),
    ("noise not a table", BASE + "noise = 3\n", ["noise must be a table"]),
    ("limits triple", BASE + "[limits]\ntau = [1.0, 2.0, 3.0]\n", ["limits.tau",
                                                                  "one number or two"]),
    ("limits negative", BASE + "[limits]\ntau = [15.0, -8.0]\n", ["limits.tau[1] = -8.0"]),
    ("limits without tau", BASE + "[limits]\ntorque = 3.0\n", ["unknown key 'torque'",
                                                              "accepted: tau"]),
    ("success key", BASE + "[success]\nbound = 0.1\n", ["unknown key 'bound' in [success]",
                                                       "accepted: after, max_error"]),
    ("success after end", BASE + "[success]\nafter = 5.0\n", ["success.after = 5.0"]),
    ("error bound", BASE + "divergence_bound = 0\n", ["divergence_bound = 0", "> 0"]),
    ("not toml", BASE + "[noise\n", ["is not valid TOML"]),
    ("quick key", BASE + "[quick]\nseed = 1\n", ["unknown key 'seed' in [quick]",
                                                  "accepted: samples, t_end"]),
]


@pytest.mark.parametrize("text, fragments", [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_bad_spec_is_refused_with_its_message(text, fragments):
    with pytest.raises(SpecError) as info:
        parse_spec(text)
    for fragment in fragments:
        assert fragment in str(info.value), str(info.value)


@pytest.mark.parametrize("case", ["unknown top key", "unknown parameter",
                                  "unknown distribution", "grid gain name"])
def test_cli_exits_2_before_any_run(case, tmp_path, capsys):
    text, fragments = next(c[1:] for c in BAD if c[0] == case)
    spec = tmp_path / "bad.toml"
    spec.write_text(text)
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as info:
        main(["sweep", "run", str(spec), "--out", str(out)])
    assert info.value.code == 2
    err = capsys.readouterr().err
    for fragment in fragments:
        assert fragment in err, err
    assert not out.exists()  # refused before the output folder, let alone a run


def test_cli_missing_spec_file(tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main(["sweep", "run", str(tmp_path / "none.toml"), "--out", str(tmp_path)])
    assert info.value.code == 2
    assert "none.toml" in capsys.readouterr().err


def test_hash_ignores_layout_and_explicit_defaults():
    a = parse_spec(BASE + UNIFORM)
    b = parse_spec("# a comment\n" + BASE.replace("t_end = 2.0", "t_end = 2\ndt = 0.001")
                   + UNIFORM.replace("low = 0.8\nhigh = 1.2", "high = 1.2\nlow = 0.8"))
    c = parse_spec(BASE.replace("samples = 4", "samples = 5") + UNIFORM)
    assert a.hash() == b.hash()
    assert a.hash() != c.hash()


def test_defaults_are_the_study_s_run_length_and_tolerated_error():
    from scara_cosim.study.experiments import EXPERIMENTS, TOLERATED_ERROR

    spec = parse_spec(BASE.replace("t_end = 2.0\n", ""))
    assert spec.t_end == EXPERIMENTS[1].t_end
    assert spec.max_error == TOLERATED_ERROR
    assert spec.hash() == parse_spec(BASE.replace("t_end = 2.0", f"t_end = {EXPERIMENTS[1].t_end}")
                                     + f"[success]\nmax_error = {TOLERATED_ERROR}\n").hash()


def test_plan_order_ids_and_columns():
    spec = parse_spec(BASE + UNIFORM + "[grid]\ndt = [0.001, 0.002]\n[grid.gains.pd]\n"
                      "kp = [30.0, [40.0, 20.0]]\n")
    runs = plan_runs(spec)
    # pd: 2 dt x 2 kp x 4 samples, id: 2 dt x 4 samples
    assert len(runs) == spec.n_runs == 16 + 8
    assert len({r.run_id for r in runs}) == len(runs)
    assert [r.controller for r in runs] == ["pd"] * 16 + ["id"] * 8
    assert [r.sample for r in runs[:4]] == [0, 1, 2, 3]
    assert columns(spec)[:7] == ("run_id", "controller", "sample", "dt", "kp_1", "kp_2", "fc1")
    # the same sample has the same plant for every controller and grid point
    by_sample = {}
    for r in runs:
        by_sample.setdefault(r.sample, set()).add(r.plant)
    assert all(len(v) == 1 for v in by_sample.values())
    # run_ids depend on the coordinates only, not on the plan's order
    again = {(r.controller, r.dt, r.gains, r.sample): r.run_id for r in plan_runs(spec)}
    assert all(again[(r.controller, r.dt, r.gains, r.sample)] == r.run_id for r in runs)


N_DRAWS = 2000


@pytest.mark.parametrize("dist, params, cdf", [
    ("uniform", {"low": 0.8, "high": 1.2}, stats.uniform(0.8, 0.4).cdf),
    ("normal", {"mean": 1.0, "std": 0.05}, stats.norm(1.0, 0.05).cdf),
    ("lognormal", {"mu": 0.1, "sigma": 0.2}, stats.lognorm(s=0.2, scale=np.exp(0.1)).cdf),
])
def test_factor_distributions(dist, params, cdf):
    draws = [draw_factor(dist, params, 7, s, "fc1") for s in range(N_DRAWS)]
    assert stats.kstest(draws, cdf).pvalue > 1e-3
    assert draws == [draw_factor(dist, params, 7, s, "fc1") for s in range(N_DRAWS)]


def test_choice_and_stream_independence():
    values = (0.5, 1.0, 2.0)
    draws = [draw_factor("choice", {"values": values}, 3, s, "fc1") for s in range(600)]
    counts = [draws.count(v) for v in values]
    assert stats.chisquare(counts).pvalue > 1e-3
    u1 = [draw_factor("uniform", {"low": 0, "high": 1}, 3, s, "fc1") for s in range(N_DRAWS)]
    u2 = [draw_factor("uniform", {"low": 0, "high": 1}, 3, s, "fc2") for s in range(N_DRAWS)]
    assert abs(np.corrcoef(u1, u2)[0, 1]) < 4.0 / np.sqrt(N_DRAWS)


def test_noise_table_statistics_and_prefix():
    table = np.array(noise_table(11, 2, 20001, 1e-4, 1e-3))
    np.testing.assert_allclose(table.std(axis=0), [1e-4, 1e-4, 1e-3, 1e-3], rtol=0.03)
    np.testing.assert_allclose(table.mean(axis=0), 0.0, atol=4 * 1e-3 / np.sqrt(20001))
    short = np.array(noise_table(11, 2, 100, 1e-4, 1e-3))
    np.testing.assert_array_equal(short, table[:100])


def test_quick_variant_replaces_its_values():
    text = BASE + "[quick]\nsamples = 2\nt_end = 1.0\n"
    full, quick = parse_spec(text), parse_spec(text, quick=True)
    assert (full.samples, full.t_end, full.quick) == (4, 2.0, False)
    assert (quick.samples, quick.t_end, quick.quick, quick.after) == (2, 1.0, True, 0.5)
    assert full.hash() != quick.hash()


def test_shipped_uncertainty_study_is_valid():
    from scara_cosim.sweep.spec import STUDIES_DIR, load_spec

    path = STUDIES_DIR / "uncertainty.toml"

    spec, quick = load_spec(path), load_spec(path, quick=True)
    assert spec.controllers == ("pd", "pdg", "id", "smcd", "smcd-designed")
    assert {u.name for u in spec.uncertain} == {"M11_0", "M11_c2", "M12_0", "M12_c2", "M22_0",
                                                "fc1", "fc2"}
    assert all(u.param_dict() == {"low": 0.8, "high": 1.2} for u in spec.uncertain)
    assert spec.noise and spec.limits and quick.n_runs < spec.n_runs


def test_a_shipped_study_is_found_by_its_name(tmp_path, monkeypatch):
    """An installed package's studies need no path: ``sweep run uncertainty``."""
    from scara_cosim.sweep import STUDIES_DIR, SpecError, find_spec, shipped_studies

    assert shipped_studies() == sorted(p.stem for p in STUDIES_DIR.glob("*.toml"))
    assert "uncertainty" in shipped_studies()
    assert find_spec("uncertainty") == STUDIES_DIR / "uncertainty.toml"
    monkeypatch.chdir(tmp_path)
    (tmp_path / "uncertainty").write_text("")  # a file of that name wins: it is what was named
    assert find_spec("uncertainty") == Path("uncertainty")
    assert find_spec("mine.toml") == Path("mine.toml")  # a file name stays a file name
    with pytest.raises(SpecError, match=r"no spec file 'uncertainy', and no shipped study of "
                                        r"that name; the shipped studies are friction_modes, "
                                        r"uncertainty"):
        find_spec("uncertainy")
