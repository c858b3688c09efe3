"""Controller FMUs with other names, another sign and degrees, mapped onto the interface: equal to pd in both loops, the CLI, sweeps, FP searches and SSP systems."""

import json
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from scara_cosim.app.export.ssp import system_structure
from scara_cosim.control import Controller, make_controller
from scara_cosim.engine import Engine
from scara_cosim.fmi.ssp_map import SSC_NAMESPACE, SSD_NAMESPACE
from scara_cosim.sim import FmuController, simulate
from scara_cosim.study import ControllerSpec, ToleranceCriterion, experiment, search_all
from scara_cosim.sweep import parse_spec, read_runs, run_sweep
from scara_cosim.tune import parse_tune_spec
from scara_cosim.tune.search import trial_tasks
from support.foreign_controller_fmus import DEGREE, FOREIGN, MAPS, ForeignFmus, degree_law

ROOT = Path(__file__).resolve().parents[1]
QUICK1, QUICK2 = experiment(1, quick=True), experiment(2, quick=True)
#: The degree FMU against pd: the same law through other roundings (x * 180/pi, gains per
#: degree), so equal only to within this, relative to each signal's largest value.
DEGREE_RTOL = 1e-12


@pytest.fixture(scope="module")
def foreign(tmp_path_factory):
    from support import controller_fmus as cf

    if cf.c_compiler() is None:
        pytest.skip("no C compiler (cc or gcc) on PATH: the controller FMUs are built from C")
    return ForeignFmus(tmp_path_factory.mktemp("foreign_fmus"))


def _equal_runs(a, b):
    assert a.status == b.status == "ok"
    assert np.array_equal(a.log.outputs, b.log.outputs)
    assert np.array_equal(a.log.torque, b.log.torque)


def _close_runs(a, b, rtol):
    assert a.status == b.status == "ok"
    for got, want in ((a.log.outputs, b.log.outputs), (a.log.torque, b.log.torque)):
        scale = np.max(np.abs(want), axis=0)
        assert np.all(np.max(np.abs(got - want), axis=0) <= rtol * scale)


class DegreeTwin(Controller):
    """The degree FMU under its map, in Python: the same operations, so the same bits."""

    name = "degree-twin"
    label = "PD in degrees (test twin)"

    def torque(self, t, xc, y, r):
        return degree_law(y[0:2], y[2:4], r[0:2], r[2:4])


@pytest.mark.parametrize("stepper", ["python", "compiled"])
@pytest.mark.parametrize("fmi_version", [2, 3])
def test_a_renamed_fmu_of_the_other_sign_mapped_is_pd_to_the_last_bit(foreign, fmi_version,
                                                                       stepper):
    fmu = foreign("simulink", fmi_version=fmi_version)
    mapped = FmuController(fmu, variable_map=MAPS["simulink"])
    assert mapped.description.inputs == tuple(f"In{i}" for i in range(1, 9))
    ours = simulate(mapped, QUICK1.t_end, stepper=stepper)
    assert ours.stepper == stepper
    _equal_runs(ours, simulate(make_controller("pd"), QUICK1.t_end, stepper=stepper))


@pytest.mark.parametrize("stepper", ["python", "compiled"])
@pytest.mark.parametrize("fmi_version", [2, 3])
def test_an_fmu_in_degrees_mapped_is_its_python_twin_and_pd_to_1e_12(foreign, fmi_version,
                                                                     stepper):
    fmu = foreign("modelica", fmi_version=fmi_version)
    mapped = FmuController(fmu, variable_map=MAPS["modelica"])
    assert mapped.gains()["kp1"] == 40.0 / DEGREE  # its own gains are per degree
    ours = simulate(mapped, QUICK1.t_end, stepper=stepper)
    _equal_runs(ours, simulate(DegreeTwin(), QUICK1.t_end, stepper="python"))
    pd = simulate(make_controller("pd"), QUICK1.t_end)
    _close_runs(ours, pd, DEGREE_RTOL)
    assert not np.array_equal(ours.log.torque, pd.log.torque)  # the roundings do differ


def test_unmapped_it_is_refused_and_a_map_for_a_law_too(foreign):
    fmu = foreign("modelica")
    with pytest.raises(ValueError, match=r"input 'theta1' is not one of the interface's inputs"):
        FmuController(fmu)
    with pytest.raises(ValueError, match=r"^controller 'pd': a variable map is for a controller "
                                         r"FMU; 'pd' is a law$"):
        ControllerSpec("pd", "pd", variable_map="theta1=q1")


def _cli(*args, cwd):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH",
                                                                                    "")]))
    return subprocess.run([sys.executable, "-m", "scara_cosim.app.cli", *args], cwd=cwd,
                          env=env, capture_output=True, text=True, check=False)


def test_the_cli_runs_it_with_its_map_and_refuses_a_bad_one_with_exit_2(foreign, tmp_path):
    fmu = str(foreign("simulink"))
    ours = _cli("run", "--controller", fmu, "--t-end", "2", "--map", MAPS["simulink"],
                "--json", "ours.json", "--quiet", cwd=tmp_path)
    pd = _cli("run", "--controller", "pd", "--t-end", "2", "--json", "pd.json", "--quiet",
              cwd=tmp_path)
    assert (ours.returncode, pd.returncode) == (0, 0), ours.stderr
    data = {n: json.loads((tmp_path / f"{n}.json").read_text()) for n in ("ours", "pd")}
    assert (data["ours"]["ise"], data["ours"]["itse"]) == (data["pd"]["ise"], data["pd"]["itse"])
    bad = {"In1=q1,In2=q1": "map entries 'In1=q1' and 'In2=q1' both read q1; each value feeds "
                            "one variable (in --map)",
           "In1=q1,tau1=0*Out1": "map entry 'tau1=0*Out1': the factor 0 must be finite and not "
                                 "zero",
           "In1=theta": "map entry 'In1=theta': 'theta' is not one of the interface's inputs"}
    for text, message in bad.items():
        proc = _cli("run", "--controller", fmu, "--t-end", "0.1", "--map", text, cwd=tmp_path)
        assert proc.returncode == 2 and message in proc.stderr, proc.stderr
    proc = _cli("run", "--controller", "pd", "--map", "In1=q1", cwd=tmp_path)
    assert proc.returncode == 2 and ("--map is for a controller FMU; --controller 'pd' is a law"
                                     in proc.stderr)


def test_experiment_on_the_cli_takes_the_map_of_its_one_fmu(foreign, tmp_path):
    fmu = str(foreign("simulink"))
    proc = _cli("experiment", "1", "--quick", "--workers", "1", "--quiet", "--controllers",
                f"pd,{fmu}", "--map", MAPS["simulink"], "--out", "x", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    table1 = json.loads((tmp_path / "x" / "table1.json").read_text())
    assert table1[fmu]["ise"] == table1["pd"]["ise"]
    proc = _cli("experiment", "1", "--quick", "--controllers", f"pd,{fmu}", "--map",
                f"other.fmu:{MAPS['simulink']}", "--out", "y", cwd=tmp_path)
    assert proc.returncode == 2
    assert f"'other.fmu' is not a controller FMU of --controllers ['{fmu}']" in proc.stderr


def test_a_sweep_spec_with_a_map_runs_on_two_workers_as_pd(foreign, tmp_path):
    fmu = str(foreign("simulink"))
    entries = "\n".join(f'{e.split("=", 1)[0]} = "{e.split("=", 1)[1]}"'
                        for e in MAPS["simulink"].split(","))
    spec = parse_spec(f"""
name = "mapped"
controllers = ["pd", "{fmu}"]
samples = 2
seed = 1
t_end = 1.0
[uncertain.fc1]
distribution = "uniform"
low = 0.9
high = 1.1
[map."{fmu}"]
{entries}
""")
    assert dict(spec.maps)[fmu].text == FmuController(fmu, variable_map=MAPS["simulink"]
                                                      ).variable_map.text
    with Engine(2) as engine:
        run_sweep(spec, tmp_path / "sweep", engine=engine, quiet=True, outputs=False)
    rows = read_runs(tmp_path / "sweep").set_index(["controller", "sample"])
    index = ["ise_x", "ise_y", "itse_x", "itse_y", "max_error", "status"]
    assert rows.loc["pd", index].equals(rows.loc[fmu, index])
    with pytest.raises(ValueError, match=r"'In3' is not one of the interface's inputs"):
        parse_spec(spec.source.replace('In3 = "qd1"\n', ""))
    with pytest.raises(ValueError, match=r"\[map\.\"pd\"\]: 'pd' is not a controller FMU"):
        parse_spec(spec.source.replace(f'[map."{fmu}"]', '[map."pd"]'))


def test_a_tuning_spec_with_a_map_gives_its_trials_the_map(foreign):
    fmu = str(foreign("simulink"))
    spec = parse_tune_spec(f"""
name = "mapped"
controllers = ["{fmu}"]
budget = 2
seed = 0
quick = true
map = {{ "{fmu}" = "{MAPS['simulink']}" }}
[gains."{fmu}".kp1]
low = 20.0
high = 60.0
""")
    (task,) = trial_tasks(spec, fmu, {"kp1": 50.0}, "plant.fmu")
    assert task.variable_map == spec.controllers[0].variable_map
    assert task.variable_map.text == FmuController(fmu, variable_map=MAPS["simulink"]
                                                   ).variable_map.text


def test_the_fp_search_snapshots_the_mapped_fmu_on_workers_as_pd(foreign):
    fmu = str(foreign("simulink"))
    mapped = ControllerSpec(fmu, fmu, variable_map=MAPS["simulink"])
    with Engine(2) as engine:
        found = search_all(["pd", mapped], engine=engine, t_perturb=QUICK2.t_perturb,
                           t_end=QUICK2.t_end, criterion=ToleranceCriterion())
    assert found[fmu].evaluations == found["pd"].evaluations
    assert found[fmu].steps_saved > 0 and found[fmu].note == ""


def _users_ssd(path: Path) -> Path:
    """The project's exported SSD rewired to the simulink FMU's names and sign, as a tool
    that exports such a controller writes it."""
    names = dict(FOREIGN["simulink"].names)
    root = system_structure(QUICK1.t_end, 1e-3, "mine")
    ssd = f"{{{SSD_NAMESPACE}}}"
    system = root.find(f"{ssd}System")
    connections = system.find(f"{ssd}Connections")
    for c in list(connections):
        if c.get("endElement") == "controller":
            if c.get("endConnector") not in names:
                connections.remove(c)  # the FMU reads these eight inputs only
                continue
            c.set("endConnector", names[c.get("endConnector")])
        if c.get("startElement") == "controller":
            c.set("startConnector", names[c.get("startConnector")])
            ET.SubElement(c, f"{{{SSC_NAMESPACE}}}LinearTransformation", factor="-1",
                          offset="0")
    ET.ElementTree(root).write(path, xml_declaration=True, encoding="UTF-8")
    return path


def test_a_users_ssd_is_the_map_in_python_and_on_the_cli(foreign, tmp_path):
    fmu = str(foreign("simulink"))
    ssd = _users_ssd(tmp_path / "system.ssd")
    ours = simulate(FmuController(fmu, variable_map=str(ssd)), 2.0)
    _equal_runs(ours, simulate(make_controller("pd"), 2.0))
    proc = _cli("run", "--controller", fmu, "--t-end", "2", "--map", str(ssd), "--json",
                "ours.json", "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "ours.json").read_text())["ise"] == ours.to_dict()["ise"]


def test_a_users_ssp_archive_runs_its_controller_under_its_connections(foreign, tmp_path):
    """``run --controller system.ssp``: the controller FMU packed in the archive, its map
    the system's connections (the other sign through a LinearTransformation) is pd, bit
    for bit; a system without its controller inside is refused with exit 2."""
    import zipfile

    ssd = _users_ssd(tmp_path / "system.ssd")
    with zipfile.ZipFile(tmp_path / "system.ssp", "w") as archive:
        archive.write(ssd, "SystemStructure.ssd")
        archive.write(foreign("simulink"), "resources/controller.fmu")
    proc = _cli("run", "--controller", "system.ssp", "--t-end", "2", "--json", "ours.json",
                "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    ours = json.loads((tmp_path / "ours.json").read_text())
    pd = simulate(make_controller("pd"), 2.0).to_dict()
    assert (ours["controller"], ours["ise"], ours["itse"]) == ("system.ssp", pd["ise"], pd["itse"])
    with zipfile.ZipFile(tmp_path / "empty.ssp", "w") as archive:
        archive.write(ssd, "SystemStructure.ssd")  # its controller's source left out
    proc = _cli("run", "--controller", "empty.ssp", "--t-end", "2", cwd=tmp_path)
    assert proc.returncode == 2
    assert ("the controller element 'controller' has the source 'resources/controller.fmu', "
            "which is not an FMU inside the archive") in proc.stderr

@pytest.mark.parametrize("foreign_name", ["simulink", "modelica"])
def test_a_mapped_fmu_is_linearised_through_its_map_as_pd(foreign, foreign_name, fmu_path):
    """The linear analysis sets the FMU's inputs and reads its torques through the map:
    the renamed FMU of the other sign and the one in degrees have pd's sampled poles (to
    1e-9, |z| about 1) and dt limit (to 1e-6 relative), as the unmapped C PD has."""
    from scara_cosim.analysis.linear.linearisation import linearisation_points
    from scara_cosim.analysis.sampled.loops import analyse_sampled

    points = linearisation_points(4)
    mapped = FmuController(foreign(foreign_name), variable_map=MAPS[foreign_name])
    ours, theirs = (analyse_sampled(c, points, [1e-3], nominal=True, margins=False,
                                    fmu=fmu_path) for c in (make_controller("pd"), mapped))
    for z_law, z_fmu in zip(ours.at[0].poles, theirs.at[0].poles):
        assert z_law.shape == z_fmu.shape and np.max(np.abs(z_law - z_fmu)) <= 1e-9
    assert abs(theirs.dt_limit.limit - ours.dt_limit.limit) <= 1e-6 * ours.dt_limit.limit
