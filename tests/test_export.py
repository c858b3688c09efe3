"""`scara-cosim export`: controller FMUs (pythonfmu) that compute what the Python controller does, and the SSP of the loop under libcosim."""

import concurrent.futures
import multiprocessing
import platform
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.ssp.ssd import read_ssd
from fmpy.validation import validate_fmu

from scara_cosim.app import controller_spec, export_controller, export_reference, export_ssp
from scara_cosim.app.cli import main
from scara_cosim.model import FlowerTrajectory, nominal_parameters
from scara_cosim.model.controller_interface import (CONTROLLER_INPUT_NAMES,
                                                    CONTROLLER_OUTPUT_NAMES, MEASURED_NAMES,
                                                    REFERENCE_NAMES)

IMPORT_PATH = "support.custom_controller_example:JointPD"
SSP_TOL = 1e-12  # rad: the SSP under libcosim against the project's loop with the same delay


class _Slave:
    """An exported FMU opened with fmpy, initialised at t = 0, its variables by name."""

    def __init__(self, path):
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName="c")
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def get(self, names):
        return tuple(self.fmu.getReal([self.vr[n] for n in names]))

    def set(self, names, values):
        self.fmu.setReal([self.vr[n] for n in names], list(values))

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


@pytest.mark.parametrize("key", ["pd", "smcd", IMPORT_PATH])
def test_cli_exports_a_valid_fmu(key, tmp_path, capsys):
    out = tmp_path / "controller.fmu"
    assert main(["export", "controller", key, "--out", str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    assert validate_fmu(str(out)) == []
    md = read_model_description(str(out))
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    assert inputs == list(CONTROLLER_INPUT_NAMES)
    assert all(float(v.start) == 0.0 and v.variability == "continuous"
               for v in md.modelVariables if v.causality == "input")
    # direct feedthrough, said explicitly: each output depends on every input
    for unknowns in (md.outputs, md.initialUnknowns):
        assert [u.variable.name for u in unknowns] == list(CONTROLLER_OUTPUT_NAMES)
        for u in unknowns:
            assert [d.name for d in u.dependencies] == list(CONTROLLER_INPUT_NAMES)
            assert set(u.dependenciesKind) == {"dependent"}


def test_an_unknown_key_exits_2_naming_it(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["export", "controller", "no-such-law", "--out", str(tmp_path / "c.fmu")])
    assert exit_.value.code == 2
    assert "'no-such-law'" in capsys.readouterr().err
    assert not (tmp_path / "c.fmu").exists()


@pytest.mark.parametrize("argv", [["export", "controller", "pd"],
                                  ["export", "ssp", "--controller", "pd"]])
def test_a_gain_the_controller_does_not_take_exits_2_naming_it(argv, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(argv + ["--gain", "pd:lp=3", "--out", str(tmp_path / "x.fmu")])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "'lp'" in err and "'kp'" in err  # the gain given and the ones it takes


def test_a_gain_is_exported_with_the_controller(tmp_path):
    out = tmp_path / "pd.fmu"
    assert main(["export", "controller", "pd", "--gain", "pd:kp=60,30", "--out", str(out)]) == 0
    spec = controller_spec("pd", {"kp": (60.0, 30.0)})
    slave = _Slave(out)
    try:
        u = np.random.default_rng(1).normal(size=len(CONTROLLER_INPUT_NAMES)).tolist()
        slave.set(CONTROLLER_INPUT_NAMES, u)
        y, r = u[:len(MEASURED_NAMES)], u[len(MEASURED_NAMES):]
        assert slave.get(CONTROLLER_OUTPUT_NAMES) == tuple(spec.build().torque(0.0, [], y, r))
    finally:
        slave.close()


@pytest.mark.parametrize("key", ["pd", "smcd"])
def test_outputs_are_the_torque_and_do_step_is_forward_euler(key, tmp_path):
    """Outputs == controller.torque(t, xc, y, r) of the inputs set; doStep(t, h) advances
    xc by h * state_derivative(t, xc, y, r) of the inputs set before it, exactly."""
    spec = controller_spec(key)
    slave = _Slave(export_controller(spec, tmp_path / f"{key}.fmu"))
    controller, rng = spec.build(), np.random.default_rng(7)
    xc, t, h = [float(v) for v in controller.initial_state()], 0.0, 1e-3
    n_y = len(MEASURED_NAMES)
    try:
        for k in range(50):
            u = (rng.normal(size=len(CONTROLLER_INPUT_NAMES)) * 0.5).tolist()
            slave.set(CONTROLLER_INPUT_NAMES, u)
            y, r = u[:n_y], u[n_y:]
            assert slave.get(CONTROLLER_OUTPUT_NAMES) == tuple(controller.torque(t, xc, y, r))
            for i, d in enumerate(controller.state_derivative(t, xc, y, r)):
                xc[i] += h * d
            slave.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            t = (k + 1) * h
            # read again after the step: the new state and time, the same inputs
            assert slave.get(CONTROLLER_OUTPUT_NAMES) == tuple(controller.torque(t, xc, y, r))
    finally:
        slave.close()
    assert key == "pd" or any(v != 0.0 for v in xc)  # SMCD's state really moved


def test_the_reference_fmu_gives_the_flower_at_its_time(tmp_path):
    path = export_reference(tmp_path / "reference.fmu")
    assert validate_fmu(str(path)) == []
    n, h = 2500, 1e-3  # more than one block of rows
    rows = FlowerTrajectory().joint_references(np.arange(n + 1) * h, nominal_parameters()).rows
    slave = _Slave(path)
    try:
        assert slave.get(REFERENCE_NAMES) == tuple(rows[0])
        for k in range(n):
            slave.fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
            assert slave.get(REFERENCE_NAMES) == tuple(rows[k + 1]), f"row {k + 1}"
    finally:
        slave.close()


def test_the_ssp_is_valid_ssp_1_0(tmp_path, fmu_path):
    ssp = export_ssp(controller_spec("smcd"), tmp_path / "loop.ssp", fmu_path, fp=3.5,
                     t_perturb=2.0, t_end=20.0)
    ssd = read_ssd(str(ssp))  # fmpy validates it (and the .ssv) against the SSP 1.0 schemas
    components = {c.name: c for c in ssd.system.elements}
    assert sorted(components) == ["controller", "plant", "reference"]
    with zipfile.ZipFile(ssp) as archive:
        for component in components.values():
            assert validate_fmu(archive.extract(component.source, tmp_path)) == []
        root = ET.fromstring(archive.read("SystemStructure.ssd"))
    binding = components["plant"].parameterBindings[0].parameterValues[0]
    assert {p.name: float(p.value) for p in binding.parameters} == {"FP": 3.5, "t_perturb": 2.0}
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}
    experiment = root.find("ssd:DefaultExperiment", ns)
    assert float(experiment.get("stopTime")) == 20.0
    algorithm = experiment.find(".//osp:FixedStepAlgorithm", ns)
    assert float(algorithm.get("baseStepSize")) == 1e-3
    wires = {(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
              c.get("endConnector")) for c in root.iter(f"{{{ns['ssd']}}}Connection")}
    assert wires == ({("plant", n, "controller", n) for n in MEASURED_NAMES}
                     | {("reference", n, "controller", n) for n in REFERENCE_NAMES}
                     | {("controller", n, "plant", n) for n in CONTROLLER_OUTPUT_NAMES})


def _run_libcosim(ssp, t_end):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_ssp_file(str(ssp))  # the step from the SSP's annotation
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    plant = execution.slave_index_from_instance_name("plant")
    vr = {v.name.decode(): v.reference for v in execution.slave_variables(plant)}
    assert execution.simulate_until(target_time=round(t_end * 1e9))
    assert execution.status().current_time == round(t_end * 1e9)
    return observer.last_real_values(plant, [vr[n] for n in MEASURED_NAMES])


@pytest.mark.slow
@pytest.mark.skipif((platform.system(), platform.machine()) not in
                    {("Linux", "x86_64"), ("Windows", "AMD64")},
                    reason="libcosimpy has no wheel for this platform")
def test_the_ssp_under_libcosim_is_the_delayed_loop(tmp_path, fmu_path):
    from scara_cosim.control import make_controller
    from scara_cosim.sim import simulate

    t_end = 130.0
    ssp = export_ssp(controller_spec("pd"), tmp_path / "loop.ssp", fmu_path, t_end=t_end)
    # in a child process: an FMU that fails fatally makes libcosim abort its host
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(1, mp_context=context) as child:
        by_libcosim = np.array(child.submit(_run_libcosim, ssp, t_end).result(timeout=300))
    delayed = simulate(make_controller("pd"), t_end, coupling="delayed").log.outputs[-1]
    undelayed = simulate(make_controller("pd"), t_end).log.outputs[-1]
    diff = np.abs(by_libcosim[:2] - delayed[:2])
    print(f"q at {t_end:g} s: libcosim - delayed loop {diff}, "
          f"libcosim - undelayed loop {np.abs(by_libcosim[:2] - undelayed[:2])}")
    assert diff.max() <= SSP_TOL


@pytest.mark.parametrize("key", ["pd", "smcd"])
def test_an_exported_controller_runs_in_the_project_as_the_built_in_law(key, tmp_path):
    from scara_cosim.control import make_controller
    from scara_cosim.sim import FmuController, simulate

    fmu = export_controller(controller_spec(key), tmp_path / f"{key}.fmu")
    ours = simulate(FmuController(fmu), 13.0)
    built_in = simulate(make_controller(key), 13.0)
    assert (ours.status, ours.coupling) == ("ok", "direct")
    for index in ("ise", "itse"):
        for axis in ("x", "y"):  # 1e-15 relative, the bound; in fact equal
            a, b = ours.to_dict()[index][axis], built_in.to_dict()[index][axis]
            assert abs(a - b) <= 1e-15 * abs(b), (index, axis, a, b)
    assert np.array_equal(ours.log.outputs, built_in.log.outputs)
