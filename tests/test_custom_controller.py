"""Your own controller by import path: run by every study and the CLI, with clear errors."""

import multiprocessing
import sys
import types
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

import custom_controller_example as example
from scara_cosim.control.registry import (ControllerError, controller_label, make_controller,
                                          resolve_controller)
from scara_cosim.study.experiments import ControllerSpec, as_spec, default_fp, run_experiment
from scara_cosim.study.paper import PAPER_FP_TOLERATED
from scara_cosim.study.robustness import search_all
from scara_cosim.study.specs import study_specs

# tests/ is on sys.path under pytest, so the module imports by its bare name here and in
# the forked workers.
OWN = "custom_controller_example:JointPD"


def test_an_import_path_resolves_to_its_class():
    assert resolve_controller(OWN) is example.JointPD
    law = make_controller(OWN, kp=(60.0, 30.0))
    assert isinstance(law, example.JointPD) and law.gains()["kp"] == (60.0, 30.0)
    assert controller_label(OWN) == "Joint PD (test module)"
    assert controller_label("custom_controller_example:Unlabelled") == "Unlabelled"


@pytest.mark.parametrize("name, gains, fragments", [
    ("no_such_module_xyz.laws:Law", {},
     ["'no_such_module_xyz.laws:Law'", "ModuleNotFoundError", "No module named "
      "'no_such_module_xyz'", "PYTHONPATH"]),
    ("custom_controller_example:Missing", {},
     ["'custom_controller_example:Missing'", "no attribute 'Missing'", "'JointPD'"]),
    ("custom_controller_example:NotAController", {},
     ["the class NotAController", "not a subclass of scara_cosim.control.base.Controller"]),
    ("custom_controller_example:not_a_class", {}, ["is a function, not a subclass"]),
    ("custom_controller_example:Incomplete", {}, ["is abstract", "torque"]),
    ("custom_controller_example:", {}, ["not an import path 'package.module:ClassName'"]),
    ("custom-controller:JointPD", {}, ["not an import path"]),
    ("lqr", {}, ["unknown controller 'lqr'", "'pd'", "import path"]),
    (OWN, {"kq": 3.0}, ["takes no argument 'kq'", "it takes ['kp', 'kv']"]),
    ("custom_controller_example:NeedsGain", {}, ["needs the argument(s) ['kp']"]),
    ("custom_controller_example:BrokenConstructor", {}, ["RuntimeError: cannot use kp=40.0"]),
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
    pd, own, changed = study_specs(["pd", OWN, "custom_controller_example:Unlabelled"],
                                   {"custom_controller_example:Unlabelled": {"kp": 60.0}})
    assert (pd.key, pd.paper) == ("pd", True)
    assert (own.key, own.controller, own.label, own.paper, own.gains) == (
        OWN, OWN, "Joint PD (test module)", False, ())
    assert changed.label == "Unlabelled with kp=60.0" and changed.gains == (("kp", 60.0),)
    assert as_spec(OWN) == own
    # No paper value: experiment 2 perturbs it as much as the SMCD variants.
    assert default_fp(OWN) == PAPER_FP_TOLERATED["smcd"] == default_fp("smcd-task")
    with pytest.raises(ControllerError, match="no attribute 'Nope'"):
        study_specs(["pd", "custom_controller_example:Nope"])
    with pytest.raises(ControllerError, match=r"takes no argument 'kq'; it takes \['kp', 'kv'\]"):
        study_specs([OWN], {OWN: {"kq": 1.0}})


def _same_run(a, b):
    """Bit-for-bit the same run: every logged sample and every index."""
    assert a.status == b.status and a.t_fail == b.t_fail
    for name in ("t", "outputs", "torque"):
        np.testing.assert_array_equal(getattr(a.log, name), getattr(b.log, name))
    da, db = a.to_dict(), b.to_dict()
    for key in ("wall_time", "controller"):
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

