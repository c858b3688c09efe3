"""The tuning study (scara_cosim.tune): its spec's checks, and trials that do not depend on the workers or on a resume."""

import json
import re

import pytest

from scara_cosim.app.cli import main
from scara_cosim.tune import TuneSpecError, parse_tune_spec

SPEC = """
name = "pd only"
controllers = ["pd"]
budget = {budget}
seed = 3
batch = 3
quick = true

[gains.pd.kp]
low = {low}
high = 400.0
scale = "log"
"""


def _spec(budget=6, low=10.0, extra=""):
    return SPEC.format(budget=budget, low=low) + extra


@pytest.mark.parametrize("text, message", [
    (_spec(budget=0), "budget = 0 must be an integer >= 1"),
    (_spec(low=500.0), "gains.pd.kp: low = 500 must be below high = 400"),
    (_spec(low=-1.0), "gains.pd.kp: a log scale needs low > 0, not -1"),
    (_spec().replace('scale = "log"', 'scale = "log"\nper_joint = "yes"'),
     "gains.pd.kp.per_joint = 'yes' must be true or false"),
    (_spec(extra="[gains.pd.kq]\nlow = 1.0\nhigh = 2.0\n"),
     "gains.pd.kq: controller 'pd' takes no argument 'kq'; it takes ['kp', 'kv']"),
    ("colour = 1\n" + _spec(), "unknown key 'colour' in the top level of spec; accepted: batch, "
     "budget, constraints, controllers, gains, map, name, "),
    ('name = "x"\ncontrollers = ["pd"]\nbudget = 2\nseed = 0\ngains = { pd = 3 }\n',
     "gains.pd must be a table ([gains.pd]), not 3"),
    (_spec().replace("budget = 6\n", ""), "spec needs budget (required: name, controllers, "),
    (_spec().replace("high = 400.0", 'high = "x"'), "gains.pd.kp.high = 'x' is not a number"),
    (_spec().replace('controllers = ["pd"]', 'controllers = ["nope"]'),
     "controllers: unknown controller key(s) ['nope']; choose from ['pd', "),
])
def test_a_bad_tuning_spec_is_refused_with_the_key_named(text, message):
    with pytest.raises(TuneSpecError) as info:
        parse_tune_spec(text)
    assert str(info.value).startswith(message), str(info.value)


def _tune_json(tmp_path, text: str, workers: int) -> dict:
    """tune.json of the study ``text``, run by the command in ``tmp_path/out``."""
    spec = tmp_path / "spec.toml"
    spec.write_text(text)
    assert main(["tune", str(spec), "--out", str(tmp_path / "out"), "--quiet",
                 "--workers", str(workers)]) == 0
    return json.loads((tmp_path / "out" / "tune.json").read_text())


def _tune(tmp_path, name, *flags):
    spec = tmp_path / "spec.toml"
    spec.write_text(_spec())
    out = tmp_path / name
    assert main(["tune", str(spec), "--out", str(out), "--quiet", *flags]) == 0
    return json.loads((out / "tune.json").read_text())["controllers"]["pd"]


def test_two_workers_give_the_trials_of_one_and_a_resume_reruns_none(tmp_path):
    one = _tune(tmp_path, "one", "--workers", "1")
    two = _tune(tmp_path, "two", "--workers", "2")
    assert one["trials"] == two["trials"] and len(one["trials"]) == 6
    # resumed in this process: the trials do not depend on the workers (just shown), and
    # a study two workers began is resumed by one
    again = _tune(tmp_path, "two", "--workers", "1", "--resume")
    assert again["trials"] == two["trials"]
    more = _tune(tmp_path, "two", "--workers", "1", "--resume", "--budget", "9")
    assert more["trials"][:6] == two["trials"] and len(more["trials"]) == 9


def test_a_dask_cluster_on_localhost_gives_the_study_of_one_local_worker(dask_cluster,
                                                                         controller_fmus,
                                                                         tmp_path):
    """--scheduler: a built-in law and a controller FMU tuned on a scheduler and two
    worker processes started as a user starts them give the trials, the best gains and
    the tolerated FPs of one worker in this process."""
    fmu = str(controller_fmus("feedthrough"))
    spec = tmp_path / "spec.toml"
    spec.write_text(_spec(budget=4).replace('controllers = ["pd"]',
                                            f'controllers = ["pd", "{fmu}"]')
                    + f'[gains."{fmu}".kp1]\nlow = 20.0\nhigh = 200.0\n'
                    "[constraints]\nfp_tolerated = 20.0\n")
    found = {}
    for name, flags in (("here", ["--workers", "1"]),
                        ("cluster", ["--scheduler", dask_cluster.scheduler.address])):
        assert main(["tune", str(spec), "--out", str(tmp_path / name), "--quiet", *flags]) == 0
        found[name] = json.loads((tmp_path / name / "tune.json").read_text())["controllers"]
    finished = dask_cluster.run_on_scheduler(lambda dask_scheduler: sum(
        prefix.state_counts["memory"] for prefix in dask_scheduler.task_prefixes.values()))
    # per controller: experiment 1 and 2 of each trial and of the paper's gains, and the
    # FP searches of the paper's and of the best gains, all on the cluster
    assert finished == 2 * (2 * 4 + 2 + 2), finished
    assert found["cluster"] == found["here"]
    assert all(len(c["trials"]) == 4 and c["paper"]["fp_tolerated"] for c in found["here"].values())


def test_a_folder_with_a_study_needs_resume(tmp_path, capsys):
    _tune(tmp_path, "one", "--workers", "1", "--budget", "1")
    with pytest.raises(SystemExit) as info:
        main(["tune", str(tmp_path / "spec.toml"), "--out", str(tmp_path / "one")])
    assert info.value.code == 2
    err = capsys.readouterr().err  # the rule of every output folder (docs/cli.md)
    assert "holds an earlier result of `tune` (report.html, study.db, tune.json)" in err
    assert "rerun with --resume to continue it or --force to replace it" in err


SURFACE = """
name = "the designed surface"
controllers = ["smcd"]
budget = 250
seed = 5
batch = 8
objective = "surface"
sampler = "cmaes"

[target]
zeta = 1.2
omega_n = 11.83

[gains.smcd.lp]
low = 0.01
high = 100.0
scale = "log"

[gains.smcd.li]
low = 1.0
high = 1000.0
scale = "log"
"""


def test_tune_finds_the_surface_design_surface_solves_in_closed_form(tmp_path):
    """The optimiser's own check, without runs: the surface gains of a damping and a
    natural frequency are design_surface's closed form; CMA-ES finds both to 1 % in the
    spec's 250 trials."""
    from scara_cosim.control import design_surface

    best = _tune_json(tmp_path, SURFACE, 1)["controllers"]["smcd"]
    lp, li = design_surface(0.5, 1.2, 11.83)   # the paper's ld, kept
    assert abs(best["best"]["gains"]["lp"] / lp - 1.0) < 0.01, best["best"]
    assert abs(best["best"]["gains"]["li"] / li - 1.0) < 0.01, best["best"]


def _evaluated(out):
    import optuna

    study = optuna.load_study(study_name="pd", storage=f"sqlite:///{out / 'study.db'}")
    stale = set(study.user_attrs.get("stale", []))
    return {t.number: (t.params, t.value, t.state.name) for t in study.trials
            if "status" in t.user_attrs and t.state.is_finished() and t.number not in stale}


def _told_yet(out) -> int:
    """How many trials the running command has told complete, read without writing:
    Optuna would create its schema if it found none, racing the command that is creating
    it. (A trial's status is stored just before it is told, so counting statuses would
    count a trial a kill then leaves running.)"""
    import sqlite3

    try:
        with sqlite3.connect(f"file:{out / 'study.db'}?mode=ro", uri=True) as db:
            return db.execute("SELECT COUNT(*) FROM trials "
                              "WHERE state = 'COMPLETE'").fetchone()[0]
    except sqlite3.Error:  # no file or no table yet, or a write under way
        return 0


def test_a_study_killed_mid_run_resumes_with_every_finished_trial_kept(tmp_path):
    """SIGKILL the command while a batch runs, then --resume: the trials finished before
    the kill are there unchanged, none is evaluated twice, and the budget is met."""
    import os
    import signal
    import subprocess
    import sys
    import time

    spec = tmp_path / "spec.toml"
    spec.write_text(_spec(budget=12).replace("batch = 3", "batch = 1"))
    out = tmp_path / "out"
    command = [sys.executable, "-m", "scara_cosim.app.cli", "tune", str(spec), "--out",
               str(out), "--workers", "1", "--quiet"]
    proc = subprocess.Popen(command, start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if _told_yet(out) >= 3:
            break
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = _evaluated(out)
    assert 3 <= len(before) < 12, before
    assert not (out / "tune.json").exists()
    subprocess.run([*command, "--resume"], check=True)
    after = _evaluated(out)
    assert {n: after[n] for n in before} == before
    assert len(after) == 12
    params = [tuple(sorted(p.items())) for p, _, _ in after.values()]
    assert len(set(params)) == len(params), (before, after)   # no trial evaluated twice


def test_an_impossible_fp_constraint_is_refused_before_any_run():
    with pytest.raises(TuneSpecError) as info:
        parse_tune_spec(_spec().replace("quick = true", "quick = true\n[constraints]\n"
                                        "fp_tolerated = 500.0"))
    assert str(info.value).startswith("constraints.fp_tolerated = 500 is impossible: FP must "
                                      "lie in [1, 169.56), below the ceiling")


def test_the_best_trial_meets_the_fp_constraint(tmp_path):
    """With FP = 40 required, the best trial is the smallest ISE among the trials whose
    experiment-2 run at FP 40 the FP search's criterion tolerates."""
    from scara_cosim.study import ToleranceCriterion, experiment, run_task, ExperimentRun

    text = _spec().replace("quick = true", "quick = true\n[constraints]\n"
                           "fp_tolerated = 40.0")
    data = _tune_json(tmp_path, text, 1)
    found = data["controllers"]["pd"]
    feasible = [t for t in found["trials"] if t["feasible"] and t["value"] is not None]
    assert found["best"]["value"] == min(t["value"] for t in feasible)
    assert any(not t["feasible"] for t in found["trials"]) or len(feasible) == 6
    two = experiment(2, quick=True)
    rerun = run_task(ExperimentRun("pd", two.t_end, fp=40.0, t_perturb=two.t_perturb,
                                   gains=found["best"]["gains"]))
    assert ToleranceCriterion().judge(rerun, two.t_perturb)[0]


def test_nsga2_gives_the_pareto_front_of_tracking_against_robustness(tmp_path):
    """Two objectives, experiment 1's ISE and experiment 2's error at FP 40: the front in
    tune.json is exactly the feasible trials no other feasible trial dominates."""
    text = _spec(budget=8).replace("quick = true", 'quick = true\nsampler = "nsga2"\n'
                                   "[constraints]\nfp_tolerated = 40.0")
    data = _tune_json(tmp_path, text, 2)
    found = data["controllers"]["pd"]
    feasible = [t for t in found["trials"] if t["feasible"] and t["value"] is not None]
    assert feasible and all(t["robustness"] is not None for t in feasible)

    def dominated(t):
        return any(o["value"] <= t["value"] and o["robustness"] <= t["robustness"]
                   and (o["value"], o["robustness"]) != (t["value"], t["robustness"])
                   for o in feasible)

    assert found["pareto"] == [t["number"] for t in feasible if not dominated(t)]
    # the paper's gains, through the same evaluation, beside the tuned ones in the report
    from scara_cosim.control import PAPER_PD_GAINS

    paper = found["paper"]
    assert paper["gains"] == {"kp": PAPER_PD_GAINS["kp"][0]} and paper["robustness"] is not None
    page = (tmp_path / "out" / "report.html").read_text()
    best = found["best"]["gains"]["kp"]
    assert f"--gain kp={best!r}" in page and f"kp = {PAPER_PD_GAINS['kp'][0]:g}" in page
    assert (tmp_path / "out" / "pareto.png").stat().st_size > 10_000
    # the tolerated FP beside them: the FP search's, as the robustness study runs it
    from scara_cosim.study import experiment, search_fp

    two = experiment(2, quick=True)
    assert paper["fp_tolerated"] == search_fp("pd", t_perturb=two.t_perturb,
                                              t_end=two.t_end).fp_tolerated
    assert "tolerated FP" in page and "ITSE" in page


def test_nsga2_needs_the_fp_of_its_robustness_objective():
    with pytest.raises(TuneSpecError) as info:
        parse_tune_spec(_spec().replace("quick = true", 'quick = true\nsampler = "nsga2"'))
    assert str(info.value) == ("sampler = 'nsga2' needs constraints.fp_tolerated and a run "
                               "objective: its second objective is experiment 2's error after "
                               "the perturbation at that FP")


def test_the_torque_limits_saturate_every_trial_run(tmp_path):
    """With tau = [2, 1] N.m, a trial's ISE is the saturated run's (the sweeps' clipping,
    run directly here), not the free one's."""
    from scara_cosim.control import PD
    from scara_cosim.sim import simulate
    from scara_cosim.study import experiment
    from scara_cosim.sweep.measurement import MeasuredController

    text = _spec(budget=2).replace("quick = true", "quick = true\n[constraints]\n"
                                   "tau = [2.0, 1.0]")
    data = _tune_json(tmp_path, text, 1)
    trial = data["controllers"]["pd"]["trials"][0]
    t_end = experiment(1, quick=True).t_end
    law = PD(**trial["gains"])
    clipped = simulate(MeasuredController(law, 0.001, None, (2.0, 1.0)), t_end).metrics
    free = simulate(PD(**trial["gains"]), t_end).metrics
    assert trial["value"] == clipped.ise_x + clipped.ise_y
    assert trial["value"] != free.ise_x + free.ise_y


def _uncertainty_rows(tmp_path, gains):
    """The stored rows of the shipped uncertainty spec's quick variant, run by the sweep
    itself for PD with ``gains``."""
    import dataclasses

    from scara_cosim.sweep import find_spec, load_spec, read_runs, run_sweep

    sweep = dataclasses.replace(load_spec(find_spec("uncertainty"), quick=True),
                                controllers=("pd",), gains=(("pd", tuple(gains.items())),),
                                gain_grid=())
    run_sweep(sweep, tmp_path / "sweep", workers=1, quiet=True)
    return read_runs(tmp_path / "sweep")


def test_the_success_constraint_is_the_uncertainty_sweeps_rate(tmp_path):
    """P(success) of a trial over the shipped uncertainty spec's quick variant, against
    the same runs made by the sweep itself (``run_sweep`` and its stored rows)."""
    text = _spec(budget=2).replace("quick = true", "quick = true\n[constraints]\n"
                                   'success = { spec = "uncertainty", p = 0.5 }')
    data = _tune_json(tmp_path, text, 2)
    trial = data["controllers"]["pd"]["trials"][0]
    rows = _uncertainty_rows(tmp_path, trial["gains"])
    assert trial["success"] == (rows["status"] == "ok").mean()
    assert trial["feasible"] == (trial["success"] >= 0.5)


def test_an_impossible_success_probability_is_refused():
    with pytest.raises(TuneSpecError) as info:
        parse_tune_spec(_spec().replace("quick = true", "quick = true\n[constraints]\n"
                                        'success = { spec = "uncertainty", p = 1.5 }'))
    assert str(info.value) == ("constraints.success.p = 1.5 is impossible: a probability of "
                               "success lies in (0, 1]")


def test_the_median_ise_objective_is_over_the_uncertainty_runs(tmp_path):
    import statistics

    text = _spec(budget=1).replace("quick = true", 'quick = true\nobjective = '
                                   '"median_ise"\n[constraints]\n'
                                   'success = { spec = "uncertainty", p = 0.5 }')
    data = _tune_json(tmp_path, text, 1)
    trial = data["controllers"]["pd"]["trials"][0]
    rows = _uncertainty_rows(tmp_path, trial["gains"])
    ise = [x + y if s in ("ok", "off-track") else float("inf")
           for x, y, s in zip(rows["ise_x"], rows["ise_y"], rows["status"])]
    assert trial["value"] == statistics.median(ise)


def test_the_median_ise_needs_an_uncertainty_spec():
    with pytest.raises(TuneSpecError) as info:
        parse_tune_spec(_spec().replace("quick = true", 'quick = true\nobjective = "median_ise"'))
    assert str(info.value) == ("objective = 'median_ise' needs constraints.success: the "
                               "median is over its uncertainty spec's runs")


def test_the_shipped_fair_comparison_is_found_by_name_and_is_no_sweep_study():
    from scara_cosim.sweep import shipped_studies
    from scara_cosim.tune import TUNING_DIR, load_tune_spec

    spec = load_tune_spec("fair_comparison")
    assert spec == load_tune_spec(TUNING_DIR / "fair_comparison.toml")
    assert [s.key for s in spec.controllers] == ["pd", "pdg", "id", "smcd"]
    assert spec.sampler == "nsga2" and spec.fp_tolerated == 20.0
    assert all(spec.gains[s.key] for s in spec.controllers)
    assert "fair_comparison" not in shipped_studies()   # `sweep` does not offer it
    with pytest.raises(TuneSpecError) as info:
        load_tune_spec("fair_comparisn")
    assert str(info.value) == ("no spec file 'fair_comparisn', and no shipped study of that "
                               "name; the shipped studies are fair_comparison")


def test_reproduce_tuned_adds_the_fair_comparison_to_the_report(tuned_reproduction, tmp_path,
                                                               capsys):
    """conftest's run: this module's spec on a budget of 2, then a quick reproduction of the
    PD (with kp changed, for tests/test_report.py) given the study's folder."""
    run = tuned_reproduction
    assert (run.tuned.parent / "spec.toml").read_text() == _spec(budget=2)
    found = json.loads((run.tuned / "tune.json").read_text())["controllers"]["pd"]
    assert len(found["trials"]) == 2
    page = (run.out / "report.md").read_text()
    assert "## Fair comparison: pd only" in page
    assert f"--gain kp={found['best']['gains']['kp']!r}" in page
    with pytest.raises(SystemExit) as info:
        main(["reproduce", "--quick", "--out", str(tmp_path / "x"), "--tuned",
              str(tmp_path / "nowhere")])
    assert info.value.code == 2
    assert f"--tuned {str(tmp_path / 'nowhere')!r}: " in capsys.readouterr().err


def test_a_controller_fmu_is_tuned_by_its_parameters_on_the_workers(controller_fmus, tmp_path):
    """A controller FMU's tunable parameters are gains: each trial's ISE is that of the
    built-in PD with the same gains (the FMU's law, checked by tests/test_controller_fmus),
    with its runs and FP searches on two workers."""
    from scara_cosim.study import ExperimentRun, experiment, run_task

    fmu = str(controller_fmus("feedthrough"))
    data = _tune_json(tmp_path, f"""
name = "an FMU"
controllers = ["{fmu}"]
budget = 3
seed = 2
batch = 3
quick = true
[constraints]
fp_tolerated = 20.0
[gains."{fmu}".kp1]
low = 20.0
high = 200.0
""", 2)
    found = data["controllers"][fmu]
    one = experiment(1, quick=True)
    for trial in found["trials"]:
        pd = run_task(ExperimentRun("pd", one.t_end, gains={"kp": [trial["gains"]["kp1"], 40.0]}))
        assert trial["value"] == pd.metrics.ise_x + pd.metrics.ise_y, trial
    assert found["paper"]["gains_from"] == "defaults" and found["paper"]["fp_tolerated"] > 20.0
    from scara_cosim.fmi import describe_controller_fmu

    start = dict(describe_controller_fmu(fmu).parameters)["kp1"]
    assert found["paper"]["gains"] == {"kp1": start}
    assert (f"scara-cosim run --controller {fmu} --t-end {one.t_end!r} --gain kp1="
            in (tmp_path / "out" / "report.html").read_text())


def test_the_tolerated_fp_is_searched_under_the_torque_limits(tmp_path):
    """The report's tolerated FP runs the FP search with the trials' torque limits. With
    tau = [10, 5], the quick SMCD is tolerated up to an FP it is not tolerated at without
    them; fresh saturated runs agree with the search's bracket on both sides."""
    from scara_cosim.study import (ExperimentRun, ToleranceCriterion, experiment, run_task,
                                   search_fp)
    from scara_cosim.sweep.measurement import MeasuredController

    data = _tune_json(tmp_path, """
name = "limited"
controllers = ["smcd"]
budget = 1
seed = 1
quick = true
[constraints]
tau = [10.0, 5.0]
[gains.smcd.delta]
low = 1.0
high = 5.0
""", 1)
    paper = data["controllers"]["smcd"]["paper"]
    two = experiment(2, quick=True)
    def clipped(law):
        return MeasuredController(law, 0.001, None, (10.0, 5.0))

    found = search_fp("smcd", t_perturb=two.t_perturb, t_end=two.t_end, saturate=clipped)
    assert paper["fp_tolerated"] == found.fp_tolerated
    assert search_fp("smcd", t_perturb=two.t_perturb, t_end=two.t_end).fp_tolerated is None
    for fp, verdict in ((found.fp_tolerated, True), (found.fp_failed, False)):
        run = run_task(ExperimentRun("smcd", two.t_end, fp=fp, t_perturb=two.t_perturb),
                       saturate=clipped)
        assert ToleranceCriterion().judge(run, two.t_perturb)[0] is verdict, fp


def test_a_law_of_your_own_by_import_path_is_tuned_as_the_builtin_it_equals(tmp_path):
    """support's JointPD is PD bit for bit: tuned beside it with the same seed and bounds,
    it is asked the same gains and gives the same objective in every trial."""
    own = "support.custom_controller_example:JointPD"
    text = (_spec(budget=4).replace('controllers = ["pd"]', f'controllers = ["pd", "{own}"]')
            + f'[gains."{own}".kp]\nlow = 10.0\nhigh = 400.0\nscale = "log"\n')
    data = _tune_json(tmp_path, text, 2)
    found = data["controllers"]
    assert found[own]["trials"] == found["pd"]["trials"]
    assert found[own]["paper"]["gains_from"] == "defaults"
    assert found["pd"]["paper"]["gains_from"] == "paper"
    assert found[own]["paper"]["gains"] == found["pd"]["paper"]["gains"]


def test_a_per_joint_gain_is_tuned_joint_by_joint_and_reruns_from_its_gain_line(tmp_path):
    """per_joint = true samples a value per joint, each in the bounds: every trial's
    objective is that of a fresh run of PD+G with the pair, and the report's --gain line
    reads back, through the CLI's own parser, to the best pair."""
    from scara_cosim.app.cli.assignments import gain as _gain
    from scara_cosim.study import ExperimentRun, experiment, run_task

    text = (_spec(budget=3).replace('controllers = ["pd"]', 'controllers = ["pdg"]')
            .replace("[gains.pd.kp]", "[gains.pdg.kp]")
            .replace('scale = "log"', 'scale = "log"\nper_joint = true'))
    data = _tune_json(tmp_path, text, 1)
    found = data["controllers"]["pdg"]
    one = experiment(1, quick=True)
    for trial in found["trials"]:
        kp = trial["gains"]["kp"]
        assert len(kp) == 2 and kp[0] != kp[1] and all(10.0 <= k <= 400.0 for k in kp), trial
        run = run_task(ExperimentRun("pdg", one.t_end, gains={"kp": tuple(kp)}))
        assert trial["value"] == run.metrics.ise_x + run.metrics.ise_y, trial
    page = (tmp_path / "out" / "report.html").read_text()
    best = found["best"]["gains"]["kp"]
    line = re.search(r"--controller pdg --t-end [0-9.]+ --gain (kp=[0-9.e+,-]+)", page).group(1)
    name, pair = _gain(line)
    assert name == "kp" and pair == tuple(best)  # every digit: the trial's own pair


def test_per_joint_needs_a_gain_the_law_takes_per_joint(controller_fmus):
    fmu = str(controller_fmus("feedthrough"))
    with pytest.raises(TuneSpecError) as info:
        parse_tune_spec(f'''name = "an FMU"
controllers = ["{fmu}"]
budget = 3
seed = 2
[gains."{fmu}".kp1]
low = 20.0
high = 200.0
per_joint = true
''')
    assert str(info.value).startswith(f"gains.{fmu}.kp1: per_joint = true needs a gain with a "
                                      f"value per joint; {fmu!r} has kp1 = ")


def test_the_untuned_gains_are_the_papers_ours_where_it_prints_none_or_the_defaults():
    """The gains beside the tuned ones: PD+G's and SMCD's as the paper prints them,
    inverse dynamics' ours (the paper prints none), a law of your own's defaults; one
    number when the joints share it, both when they differ (PD+G's kp)."""
    from scara_cosim.control import PAPER_PD_GAINS, PAPER_PDG_GAINS, PAPER_SMCD_GAINS
    from scara_cosim.tune.run import _untuned_gains

    own = "support.custom_controller_example:JointPD"
    text = (_spec().replace('controllers = ["pd"]',
                            f'controllers = ["pdg", "id", "smcd", "{own}"]')
            .replace("[gains.pd.kp]", "[gains.pdg.kp]")
            + "[gains.id.kv]\nlow = 1.0\nhigh = 60.0\n[gains.smcd.beta]\nlow = 0.1\n"
            f'high = 10.0\n[gains."{own}".kp]\nlow = 10.0\nhigh = 400.0\n')
    spec = parse_tune_spec(text)
    found = {c.key: _untuned_gains(spec, c) for c in spec.controllers}
    assert found["pdg"] == {"gains": {"kp": list(PAPER_PDG_GAINS["kp"])}, "gains_from": "paper"}
    assert found["id"] == {"gains": {"kv": PAPER_PD_GAINS["kv"][0]}, "gains_from": "ours"}
    assert found["smcd"] == {"gains": {"beta": PAPER_SMCD_GAINS["beta"]}, "gains_from": "paper"}
    assert found[own] == {"gains": {"kp": PAPER_PD_GAINS["kp"][0]}, "gains_from": "defaults"}


@pytest.mark.parametrize("flags, message", [
    (["--budget", "0"], "argument --budget: --budget '0' must be >= 1"),
    ([], "budget = 0 must be an integer >= 1"),
])
def test_the_command_exits_2_naming_the_bad_value_before_any_run(tmp_path, capsys, flags,
                                                                  message):
    spec = tmp_path / "spec.toml"
    spec.write_text(_spec(budget=0 if not flags else 2))
    with pytest.raises(SystemExit) as info:
        main(["tune", str(spec), "--out", str(tmp_path / "out"), *flags])
    assert info.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
