"""A controller FMU's integer, Boolean and enumeration parameters (mode switches): checked by type, set with their own FMI calls, from Python, `run --gain` and a spec."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from scara_cosim.control import make_controller
from scara_cosim.control.joint_space import PD
from scara_cosim.sim import FmuController, simulate

ROOT = Path(__file__).resolve().parents[1]
T_END = 1.5
# Each switch of the variant "switches" (tests/support/controller_fmus.py's SWITCHES) that
# turns the velocity term off, given as Python, the CLI and TOML give it.
P_ONLY = ({"mode": 1}, {"mode": 1.0}, {"use_kv": False}, {"use_kv": "false"}, {"use_kv": 0},
          {"law": "P"}, {"law": 2})


class POnly(PD):
    """The PD's law with kv = 0: the twin of the FMU with its velocity term off (PD itself
    refuses kv = 0, a gain it takes > 0)."""

    def law_parameters(self) -> tuple[float, ...]:
        return (*self._kp, 0.0, 0.0)


def _same_run(a, b) -> bool:
    return (a.status == b.status == "ok" and np.array_equal(a.log.outputs, b.log.outputs)
            and np.array_equal(a.log.torque, b.log.torque))


@pytest.mark.parametrize("fmi_version", [2, 3])
@pytest.mark.parametrize("stepper", ["python", "compiled"])
def test_the_switches_select_pd_or_p_only_bit_for_bit(controller_fmus, fmi_version, stepper):
    """Untouched (mode 0, use_kv true, law PD) the FMU is the PD; each switch alone makes
    it the PD with kv = 0, in either loop. The C FMU refuses a switch set by SetReal, so a
    run that ends "ok" set each through its own type's call."""
    fmu = controller_fmus("switches", fmi_version)
    pd = simulate(make_controller("pd"), T_END, stepper=stepper)
    p_only = simulate(POnly(), T_END, stepper=stepper)
    assert not np.array_equal(pd.log.torque, p_only.log.torque)  # the switch shows
    assert _same_run(simulate(FmuController(fmu), T_END, stepper=stepper), pd)
    assert _same_run(simulate(FmuController(fmu, {"mode": 0, "use_kv": True, "law": "PD"}),
                              T_END, stepper=stepper), pd)
    for switch in P_ONLY:
        assert _same_run(simulate(FmuController(fmu, switch), T_END, stepper=stepper),
                         p_only), switch


def test_the_description_gives_each_parameter_its_type_and_start(controller_fmus):
    from scara_cosim.fmi import describe_controller_fmu

    for fmi_version, integer in ((2, "Integer"), (3, "Int32")):
        found = describe_controller_fmu(controller_fmus("switches", fmi_version))
        starts = dict(found.parameters)
        assert (starts["mode"], starts["use_kv"], starts["law"]) == (0, True, 1)
        assert [type(starts[n]) for n in ("kp1", "mode", "use_kv", "law")] == [
            float, int, bool, int]
        kinds = dict(found.parameter_types)
        assert [kinds[n].type for n in ("kp1", "mode", "use_kv", "law")] == [
            "Real" if fmi_version == 2 else "Float64", integer, "Boolean", "Enumeration"]
        assert (kinds["mode"].low, kinds["mode"].high) == (0, 1)  # its min and max
        assert kinds["law"].items == (("PD", 1), ("P", 2))


@pytest.mark.parametrize("gain, takes", [
    ({"mode": 2}, "mode (Integer) takes an integer from 0 to 1"),
    ({"mode": 0.5}, "mode (Integer) takes an integer from 0 to 1"),
    ({"mode": True}, "mode (Integer) takes an integer from 0 to 1"),
    ({"mode": "PD"}, "mode (Integer) takes an integer from 0 to 1"),
    ({"use_kv": "yes"}, "use_kv (Boolean) takes true, false, 1 or 0"),
    ({"use_kv": 2}, "use_kv (Boolean) takes true, false, 1 or 0"),
    ({"law": "PI"}, "law (Enumeration) takes one of its items PD (1), P (2), by name or value"),
    ({"law": 3}, "law (Enumeration) takes one of its items PD (1), P (2), by name or value"),
    ({"kp1": "fast"}, "kp1 (Real) takes a finite number"),
    ({"kp1": float("inf")}, "kp1 (Real) takes a finite number"),
])
def test_a_value_its_type_does_not_take_is_refused_naming_both(controller_fmus, gain, takes):
    fmu = controller_fmus("switches", 2)
    (name, value), = gain.items()
    with pytest.raises(ValueError) as raised:
        FmuController(fmu, gain)
    assert str(raised.value) == (f"controller FMU {fmu}: parameter {name}={value!r} is not "
                                 f"valid: {takes}")


def _run_cli(args, cwd) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "scara_cosim.app.cli", *args], cwd=cwd,
                          env=env, capture_output=True, text=True, timeout=120)


def test_run_sets_each_switch_from_the_command_line(controller_fmus, tmp_path):
    """``run --gain law=P`` (a word), ``use_kv=false`` and ``mode=1`` each give the P-only
    twin's indexes exactly (JSON keeps a float's every digit); a value the type does not
    take exits 2 with the message naming it."""
    fmu = controller_fmus("switches", 3)
    twin = simulate(POnly(), T_END).metrics
    for gain in ("law=P", "use_kv=false", "mode=1"):
        out = tmp_path / f"{gain}.json"
        proc = _run_cli(["run", "--controller", str(fmu), "--t-end", str(T_END), "--quiet",
                         "--gain", gain, "--json", str(out)], tmp_path)
        assert (proc.returncode, proc.stderr) == (0, ""), proc.stderr
        result = json.loads(out.read_text())
        assert result["ise"] == {"x": twin.ise_x, "y": twin.ise_y}, gain
        assert result["itse"] == {"x": twin.itse_x, "y": twin.itse_y}, gain
    proc = _run_cli(["run", "--controller", str(fmu), "--t-end", str(T_END), "--quiet",
                     "--gain", "law=PI"], tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.rstrip().endswith(
        f"controller FMU {fmu}: parameter law='PI' is not valid: law (Enumeration) takes one "
        "of its items PD (1), P (2), by name or value"), proc.stderr


def test_a_sweep_spec_sets_switches_and_refuses_a_bad_one(controller_fmus):
    """TOML's true/false, strings and integers reach the FMU's parameter check; a law
    still refuses a boolean gain."""
    from scara_cosim.sweep import SpecError, parse_spec

    fmu = str(controller_fmus("switches", 2))

    def spec(gains: str, key: str = fmu) -> str:
        return (f'name = "switches"\ncontrollers = ["{key}"]\nsamples = 1\nseed = 0\n'
                f't_end = 1.0\n[gains."{key}"]\n{gains}\n')

    parsed = parse_spec(spec('use_kv = false\nlaw = "P"\nmode = 1'))
    built = parsed.controller_spec(fmu).build()
    assert built.parameter_values() == {"use_kv": False, "law": 2, "mode": 1}
    with pytest.raises(SpecError, match=r"parameter law='PI' is not valid: law \(Enumeration\)"):
        parse_spec(spec('law = "PI"'))
    with pytest.raises(SpecError, match=r"gains.pd.kp = True is not a number"):
        parse_spec(spec("kp = true", key="pd"))


def test_a_sweep_grids_an_enumeration_by_its_item_names(controller_fmus, tmp_path):
    """grid.gains law = ["PD", "P"]: the grid's column holds the items' values (1, 2) and
    each run's ISE is that of the law its item selects (the PD, the P-only twin)."""
    from scara_cosim.app.cli import main
    from scara_cosim.sweep.store import read_runs

    fmu = str(controller_fmus("switches", 2))
    spec = tmp_path / "spec.toml"
    spec.write_text(f'name = "switches"\ncontrollers = ["{fmu}"]\nsamples = 1\nseed = 0\n'
                    f't_end = 1.0\n[gains."{fmu}"]\nuse_kv = true\n'
                    f'[grid.gains."{fmu}"]\nlaw = ["PD", "P"]\n')
    assert main(["sweep", "run", str(spec), "--out", str(tmp_path / "out"), "--workers", "1",
                 "--quiet"]) == 0
    table = read_runs(tmp_path / "out").sort_values("law")
    assert table["law"].tolist() == [1.0, 2.0]
    for law, twin in zip(table.itertuples(), (make_controller("pd"), POnly())):
        metrics = simulate(twin, 1.0).metrics
        assert (law.ise_x, law.ise_y) == (metrics.ise_x, metrics.ise_y), law.law


def test_a_study_commands_gain_takes_a_word_for_a_controller_fmu_only():
    import argparse

    from scara_cosim.app.cli.assignments import keyed_gain

    assert keyed_gain("build/my_pd.fmu:law=P") == ("build/my_pd.fmu", "law", "P")
    assert keyed_gain("build/my_pd.fmu:use_kv=false") == ("build/my_pd.fmu", "use_kv", "false")
    with pytest.raises(argparse.ArgumentTypeError,
                       match=r"--gain 'pd:kp=fast': 'fast' is not a number or a pair 'a,b'$"):
        keyed_gain("pd:kp=fast")
