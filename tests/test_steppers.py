"""Tests of the master's step engines (one stepper each, chosen once), the one Coupling type and the --stepper flag with its old name --loop."""

import json

import numpy as np
import pytest

from scara_cosim.app.cli import main
from scara_cosim.app.cli.program import build_parser
from scara_cosim.control.registry import make_controller
from scara_cosim.fmi.build import built_fmu
from scara_cosim.fmi.co_simulation import Plant
from scara_cosim.fmi.coupling import Coupling
from scara_cosim.sim.master import Master, simulate
from scara_cosim.sim.steppers import (CompiledStepper, FmuStepper, HeldStepper,
                                      PythonStepper)

__all__ = []

#: The commands that take the step engine's flag.
WITH_STEPPER = (["run", "--controller", "pd"], ["experiment", "1", "--out", "x"],
                ["robustness", "--out", "x"], ["reproduce", "--out", "x"],
                ["sweep", "run", "spec.toml", "--out", "x"], ["forensics", "--out", "x"])


@pytest.fixture(scope="module")
def plant():
    p = Plant(built_fmu(2))
    yield p
    p.close()


def _same_run(a, b) -> None:
    for name in ("t", "outputs", "torque", "reference"):
        assert np.array_equal(getattr(a.log, name), getattr(b.log, name)), name
    assert (a.status, a.t_fail, a.metrics, a.coupling) == (b.status, b.t_fail, b.metrics,
                                                           b.coupling)


def test_a_coupling_spelled_either_way_gives_the_same_run(plant):
    runs = [simulate(make_controller("pd"), 0.5, plant=plant, stepper="python", coupling=c)
            for c in ("delayed", "one-step delay", Coupling.DELAYED)]
    for other in runs[1:]:
        _same_run(runs[0], other)
    assert runs[0].coupling is Coupling.DELAYED
    assert runs[0].to_dict()["coupling"] == "one-step delay"
    direct = simulate(make_controller("pd"), 0.5, plant=plant, stepper="python")
    assert direct.coupling is Coupling.DIRECT and direct.to_dict()["coupling"] == "direct"
    # the delay is real: the first torque of the delayed run is the hold's 0
    assert np.array_equal(runs[0].log.torque[0], [0.0, 0.0])
    assert not np.array_equal(runs[0].log.torque[1:], direct.log.torque[1:])


def test_a_coupling_the_master_does_not_know_is_one_line_naming_it(plant):
    with pytest.raises(ValueError, match="coupling='late' is not one of direct, delayed"):
        Master(make_controller("pd"), 0.1, plant=plant, coupling="late")


def test_each_run_gets_the_stepper_of_its_controller_and_coupling(plant, controller_fmus):
    pd = make_controller("pd")
    cases = [(pd, "python", None, PythonStepper, "python"),
             (pd, "compiled", None, CompiledStepper, "compiled"),
             (pd, "auto", "delayed", HeldStepper, "python")]
    for controller, stepper, coupling, kind, name in cases:
        master = Master(controller, 0.1, plant=plant, stepper=stepper, coupling=coupling)
        assert (type(master._engine), master.stepper) == (kind, name)
        master.free()
    from scara_cosim.sim.fmu_controller import FmuController

    master = Master(FmuController(controller_fmus("delayed")), 0.1, plant=plant,
                    stepper="python")
    assert (type(master._engine), master.stepper, master.coupling) == (
        FmuStepper, "python", Coupling.DELAYED)
    master.free()


def test_loop_is_a_hidden_alias_of_stepper():
    parser = build_parser()
    for argv in WITH_STEPPER:
        assert parser.parse_args(argv).stepper == "auto"
        for flag in ("--stepper", "--loop"):
            assert parser.parse_args([*argv, flag, "python"]).stepper == "python"
    for argv in (["run"], ["reproduce"], ["sweep", "run"]):
        sub = parser
        for word in argv:  # the sub-command's own parser, for its help
            sub = next(a for a in sub._actions if hasattr(a, "choices")
                       and isinstance(a.choices, dict)).choices[word]
        text = sub.format_help()
        assert "--stepper" in text and "--loop" not in text, text


def test_loop_still_runs_as_stepper_does(tmp_path, capsys):
    outs = {}
    for flag in ("--stepper", "--loop"):
        out = tmp_path / f"{flag[2:]}.json"
        assert main(["run", "--controller", "pd", "--t-end", "0.2", flag, "python",
                     "--quiet", "--json", str(out)]) == 0
        outs[flag] = json.loads(out.read_text())
    assert outs["--loop"]["loop"] == "python"
    assert {k: v for k, v in outs["--loop"].items() if k != "wall_time"} == {
        k: v for k, v in outs["--stepper"].items() if k != "wall_time"}
    with pytest.raises(SystemExit) as info:
        main(["run", "--controller", "pd", "--loop", "fast"])
    assert info.value.code == 2 and "'fast'" in capsys.readouterr().err

