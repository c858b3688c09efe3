"""Your own controller by import path: run by every study and the CLI, with clear errors."""

import argparse
import json
import multiprocessing
import sys
import types
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from support import custom_controller_example as example
from scara_cosim.app.cli.assignments import keyed_gain
from scara_cosim.app.cli import main
from scara_cosim.control.registry import (ControllerError, controller_label, make_controller,
                                          resolve_controller)
from scara_cosim.study import ControllerSpec, as_spec, run_experiment
from scara_cosim.study.experiments import default_fp
from scara_cosim.study.paper import PAPER_FP_TOLERATED
from scara_cosim.study.robustness import search_all
from scara_cosim.study.specs import study_specs

# tests/ is on sys.path under pytest, so the module imports as
# support.custom_controller_example here and in the forked workers.
OWN = "support.custom_controller_example:JointPD"


def test_an_import_path_resolves_to_its_class():
    assert resolve_controller(OWN) is example.JointPD
    law = make_controller(OWN, kp=(60.0, 30.0))
    assert isinstance(law, example.JointPD) and law.gains()["kp"] == (60.0, 30.0)
    assert controller_label(OWN) == "Joint PD (test module)"
    assert controller_label("support.custom_controller_example:Unlabelled") == "Unlabelled"


@pytest.mark.parametrize("name, gains, fragments", [
    ("no_such_module_xyz.laws:Law", {},
     ["'no_such_module_xyz.laws:Law'", "ModuleNotFoundError", "No module named "
      "'no_such_module_xyz'", "PYTHONPATH"]),
    ("support.custom_controller_example:Missing", {},
     ["'support.custom_controller_example:Missing'", "no attribute 'Missing'", "'JointPD'"]),
    ("support.custom_controller_example:NotAController", {},
     ["the class NotAController", "not a subclass of scara_cosim.control.base.Controller"]),
    ("support.custom_controller_example:not_a_class", {}, ["is a function, not a subclass"]),
    ("support.custom_controller_example:Incomplete", {}, ["is abstract", "torque"]),
    ("support.custom_controller_example:", {}, ["not an import path 'package.module:ClassName'"]),
    ("custom-controller:JointPD", {}, ["not an import path"]),
    ("lqr", {}, ["unknown controller 'lqr'", "'pd'", "import path"]),
    (OWN, {"kq": 3.0}, ["takes no argument 'kq'", "it takes ['kp', 'kv']"]),
    ("support.custom_controller_example:NeedsGain", {}, ["needs the argument(s) ['kp']"]),
    ("support.custom_controller_example:BrokenConstructor", {}, ["RuntimeError: cannot use kp=40.0"]),
    (OWN, {"kp": -1.0}, [f"controller '{OWN}'", "kp[0]=-1.0"]),
])
def test_a_name_that_does_not_resolve_says_why(name, gains, fragments):
    with pytest.raises(ControllerError) as info:
        make_controller(name, **gains)
    for text in fragments:
        assert text in str(info.value), str(info.value)
    assert isinstance(info.value, ValueError)  # existing `except ValueError` still catch it


def test_a_module_that_fails_on_import_is_named_with_its_error(tmp_path, monkeypatch):
    (tmp_path / "failing_law_module.py").write_text("raise RuntimeError('no licence')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ControllerError, match=r"'failing_law_module:Law': cannot import module "
                       r"'failing_law_module': RuntimeError: no licence"):
        resolve_controller("failing_law_module:Law")


def test_a_worker_that_cannot_import_the_module_says_so(monkeypatch):
    """The parent has the module (only in memory here); a fresh worker process has not."""
    module = types.ModuleType("only_in_the_parent")
    module.JointPD = example.JointPD
    monkeypatch.setitem(sys.modules, "only_in_the_parent", module)
    assert isinstance(make_controller("only_in_the_parent:JointPD"), example.JointPD)
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        future = pool.submit(make_controller, "only_in_the_parent:JointPD")
        with pytest.raises(ControllerError) as info:
            future.result()
    message = str(info.value)
    for text in ("'only_in_the_parent:JointPD'", "No module named 'only_in_the_parent'",
                 "in worker process", "must be importable there too"):
        assert text in message, message


def test_a_study_takes_an_import_path_beside_its_own_keys():
    pd, own, changed = study_specs(["pd", OWN, "support.custom_controller_example:Unlabelled"],
                                   {"support.custom_controller_example:Unlabelled": {"kp": 60.0}})
    assert (pd.key, pd.paper) == ("pd", True)
    assert (own.key, own.controller, own.label, own.paper, own.gains) == (
        OWN, OWN, "Joint PD (test module)", False, ())
    assert changed.label == "Unlabelled with kp=60.0" and changed.gains == (("kp", 60.0),)
    assert as_spec(OWN) == own
    # No paper value: experiment 2 perturbs it as much as the SMCD variants.
    assert default_fp(OWN) == PAPER_FP_TOLERATED["smcd"] == default_fp("smcd-task")
    with pytest.raises(ControllerError, match="no attribute 'Nope'"):
        study_specs(["pd", "support.custom_controller_example:Nope"])
    with pytest.raises(ControllerError, match=r"takes no argument 'kq'; it takes \['kp', 'kv'\]"):
        study_specs([OWN], {OWN: {"kq": 1.0}})


def _same_run(a, b):
    """Bit-for-bit the same run: every logged sample and every index."""
    assert a.status == b.status and a.t_fail == b.t_fail
    for name in ("t", "outputs", "torque"):
        np.testing.assert_array_equal(getattr(a.log, name), getattr(b.log, name))
    da, db = a.to_dict(), b.to_dict()
    for key in ("wall_time", "controller", "loop"):
        da.pop(key), db.pop(key)
    assert da == db


def test_own_pd_equals_the_registry_pd_in_experiment_2_on_two_workers():
    """JointPD is PD's law in another form: same runs exactly, also with changed gains."""
    specs = ["pd", OWN, ControllerSpec("pd-60", "pd", (("kp", 60.0),), "PD 60"),
             ControllerSpec("own-60", OWN, (("kp", 60.0),))]
    runs = run_experiment(2, specs, quick=True, workers=2, fp=40.0)
    _same_run(runs["pd"], runs[OWN])
    _same_run(runs["pd-60"], runs["own-60"])
    assert runs[OWN].controller == OWN  # the path, as given: the run can be redone
    assert runs[OWN].fp == 40.0 and runs[OWN].t_perturb == 13.0
    assert runs["own-60"].metrics.ise_x != runs[OWN].metrics.ise_x  # the gain acts


def test_own_pd_has_the_registry_pd_fp_search_on_two_workers():
    found = search_all(["pd", OWN], workers=2, t_perturb=2.0, t_end=4.0, tol=5.0)
    pd, own = found["pd"], found[OWN]
    assert own.controller == OWN and own.paper_fp is None and pd.paper_fp == 110.0
    assert (own.fp_tolerated, own.fp_failed) == (pd.fp_tolerated, pd.fp_failed)
    assert own.evaluations == pd.evaluations
    assert own.trajectory_ceiling == pd.trajectory_ceiling


@pytest.mark.parametrize("text, expected", [
    ("pd:kp=60", ("pd", "kp", 60.0)),
    ("pd:kp=60,30", ("pd", "kp", (60.0, 30.0))),
    ("mypkg.laws:MyLaw:kv=12", ("mypkg.laws:MyLaw", "kv", 12.0)),
])
def test_keyed_gain_takes_an_import_path_key(text, expected):
    assert keyed_gain(text) == expected


@pytest.mark.parametrize("text", ["kp=60", "pd:=3", ":kp=3", "pd:kp", "mypkg.laws:MyLaw:kp=x"])
def test_keyed_gain_rejects_a_malformed_flag(text):
    with pytest.raises(argparse.ArgumentTypeError, match=repr(text).replace("(", r"\(")):
        keyed_gain(text)


def test_cli_run_and_experiment_take_an_import_path_with_gains(tmp_path, capsys):
    own, pd = tmp_path / "own.json", tmp_path / "pd.json"
    for name, path in ((OWN, own), ("pd", pd)):
        assert main(["run", "--controller", name, "--t-end", "2", "--gain", "kp=60,30",
                     "--json", str(path), "--quiet"]) == 0
    a, b = json.loads(own.read_text()), json.loads(pd.read_text())
    assert (a["controller"], a["ise"], a["itse"]) == (OWN, b["ise"], b["itse"])
    out = tmp_path / "exp"
    assert main(["experiment", "1", "--quick", "--out", str(out), "--controllers",
                 f"pd,{OWN}", "--gain", f"{OWN}:kp=60", "--gain", "pd:kp=60", "--quiet"]) == 0
    table = json.loads((out / "table1.json").read_text())
    assert list(table) == ["pd", OWN] and table[OWN]["ise"] == table["pd"]["ise"]
    assert (out / "experiment1_support.custom_controller_example-JointPD.csv").is_file()


@pytest.mark.parametrize("argv, fragments", [
    (["run", "--controller", "no_such_module_xyz:Law", "--t-end", "1"],
     ["'no_such_module_xyz:Law'", "No module named 'no_such_module_xyz'"]),
    (["run", "--controller", "support.custom_controller_example:NotAController", "--t-end", "1"],
     ["not a subclass of scara_cosim.control.base.Controller"]),
    (["run", "--controller", OWN, "--t-end", "1", "--gain", "lp=3"],
     ["takes no argument 'lp'", "['kp', 'kv']"]),
    (["reproduce", "--quick", "--out", "{tmp}", "--controllers",
      "pd,support.custom_controller_example:Missing"], ["no attribute 'Missing'"]),
    (["robustness", "--quick", "--out", "{tmp}", "--controllers", OWN, "--gain", f"{OWN}:kq=1"],
     ["takes no argument 'kq'", "it takes ['kp', 'kv']"]),
    (["experiment", "1", "--quick", "--out", "{tmp}", "--controllers", "pd,lqr"],
     ["unknown controller key(s) ['lqr']", "import path"]),
])
def test_cli_exits_2_naming_the_controller(argv, fragments, tmp_path, capsys):
    argv = [a.replace("{tmp}", str(tmp_path / "out")) for a in argv]
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    for text in fragments:
        assert text in err, err


def test_cli_exits_2_when_a_worker_cannot_import(tmp_path, capsys, monkeypatch):
    """A worker's import error reaches the parent as a ControllerError: usage error, not a crash."""
    def worker_fails(*args, **kwargs):
        raise ControllerError("controller 'm:Law': cannot import module 'm' (in worker process 7)")

    # the handler imports it from the study's face when it runs (tests/test_startup.py)
    monkeypatch.setattr("scara_cosim.study.run_experiment", worker_fails)
    with pytest.raises(SystemExit) as info:
        main(["experiment", "1", "--quick", "--out", str(tmp_path), "--controllers", OWN])
    assert info.value.code == 2
    assert "error: controller 'm:Law': cannot import module 'm' (in worker process 7)" in \
        capsys.readouterr().err


def _without(entry, *keys):
    return {k: v for k, v in entry.items() if k not in keys}


def test_reproduce_quick_runs_an_own_controller_from_pythonpath(foreign_reproduction):
    """The CLI in a fresh process, the module found through PYTHONPATH only (cwd elsewhere);
    the run shared with tests/test_controller_fmus.py has two controller FMUs besides."""
    run = foreign_reproduction
    own, out = run.own, run.out
    table1 = json.loads((out / "table1.json").read_text())
    assert list(table1) == ["pd", own, run.fmu, str(run.delayed)]
    assert table1[own]["controller"] == own
    # each its own log file ("log"): the rest is the PD's
    assert _without(table1[own], "controller", "wall_time", "loop", "log") == _without(
        table1["pd"], "controller", "wall_time", "loop", "log")
    found = json.loads((out / "robustness.json").read_text())
    assert found[own]["paper_fp"] is None and found["pd"]["paper_fp"] == 110.0
    assert _without(found[own], "controller", "wall_time", "paper_fp", "loop") == _without(
        found["pd"], "controller", "wall_time", "paper_fp", "loop")
    assert json.loads((out / "experiment2.json").read_text())[own]["fp"] == \
        PAPER_FP_TOLERATED["smcd"]
    poles = json.loads((out / "poles.json").read_text())
    assert poles["nominal"][own] == poles["nominal"]["pd"]
    rows = {r["controller"]: r for r in poles["fp_table"]}
    assert rows[own]["paper"] is None and rows["pd"]["paper"] == 110.0
    report = (out / "report.md").read_text()
    ise_x, ise_y = (f"{table1[own]['ise'][axis]:.4g}" for axis in ("x", "y"))
    # the paper has no column for it; quick mode has no difference column
    assert f"| Joint PD (test module) | ISE | {ise_x} | - | {ise_y} | - |" in report
    assert f"Joint PD (test module) = `{own}`" in report
    assert (out / "experiment1_tests.support.custom_controller_example-JointPD.csv").is_file()


def test_the_control_package_is_its_own_face():
    """A user imports the interface from the package, as the docs' examples do
    (tests/test_faces.py checks every face as a whole)."""
    from scara_cosim.control import Controller, ControllerError, make_controller
    from scara_cosim.control.base import Controller as home_class
    from scara_cosim.control.registry import ControllerError as home_error
    from scara_cosim.control.registry import make_controller as home_factory

    assert (Controller, ControllerError, make_controller) == (home_class, home_error, home_factory)
