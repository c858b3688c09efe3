"""The FMU as a package: standard checkers, one source for every variable, shipped sources."""

import shutil
import subprocess
import sys
import zipfile
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from fmpy.validation import validate_fmu

import fmu_util
from scara_cosim.model.parameters import nominal_parameters, plant_variables

EXPECTED_UNITS = {
    "tau1": "N.m", "tau2": "N.m", "q1": "rad", "q2": "rad", "qd1": "rad/s", "qd2": "rad/s",
    "x": "m", "y": "m", "FP": "1", "t_perturb": "s",
}


def test_fmpy_validate_finds_no_problem(fmu_path):
    assert validate_fmu(str(fmu_path)) == []


def test_fmu_manipulation_toolbox_check_passes(fmu_path):
    fmutool = Path(sys.executable).parent / "fmutool"
    proc = subprocess.run([str(fmutool), "-input", str(fmu_path), "-check"],
                          capture_output=True, text=True, timeout=120)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "seems to be compliant with FMI-2.0" in out, out
    assert "No semantic error" in out, out
    assert "ERROR" not in out, out


def test_interface_is_the_spec_table(fmu_files):
    md = fmu_files.md
    assert md.fmiVersion == "2.0"
    assert md.coSimulation.modelIdentifier == md.modelExchange.modelIdentifier == "ScaraSR800"
    for kind in (md.coSimulation, md.modelExchange):
        assert kind.canGetAndSetFMUstate and kind.canSerializeFMUstate
        assert kind.providesDirectionalDerivative
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    assert md.numberOfEventIndicators == 2
    v = fmu_files.variables
    assert {n for n in v if v[n].causality == "input"} == {"tau1", "tau2"}
    assert {n for n in v if v[n].causality == "output"} == {"q1", "q2", "qd1", "qd2", "x", "y"}
    for name, unit in EXPECTED_UNITS.items():
        assert v[name].unit == unit, name
    for state in ("q1", "q2", "qd1", "qd2"):
        assert v[state].initial == "exact"
    assert [s.name for s in [d.variable for d in md.derivatives]] == [
        "der(q1)", "der(q2)", "der(qd1)", "der(qd2)"]
    assert v["FP"].variability == "tunable" and v["t_perturb"].variability == "tunable"


def _c_start_values(files):
    """Read every variable from a fresh instance in initialization mode (its C start values)."""
    fmu = fmu_util.instantiate(files, "cs", initialize=False)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    values = dict(zip(files.vr, fmu.getReal(list(files.vr.values()))))
    fmu.exitInitializationMode()
    fmu.terminate()
    fmu.freeInstance()
    return values


def test_model_description_c_and_python_agree(fmu_files):
    python_vars = plant_variables()
    md_vars = fmu_files.md.modelVariables
    assert [v.name for v in md_vars] == [v.name for v in python_vars]
    c_values = _c_start_values(fmu_files)
    nominal = nominal_parameters().as_start_values()
    # every FMU parameter, and nothing else, is a field of PlantParameters, in FMU order
    assert list(nominal) == [v.name for v in md_vars if v.causality == "parameter"]
    for py, md in zip(python_vars, md_vars):
        assert md.valueReference == py.value_reference, py.name
        assert md.causality == py.causality and md.variability == py.variability, py.name
        assert md.unit == py.unit, py.name
        if py.start is None:
            continue
        assert float(md.start) == py.start, py.name
        assert c_values[py.name] == py.start, py.name
        if py.causality == "parameter":
            assert nominal[py.name] == py.start, py.name
    # the coefficients are those printed in the paper (docs/model.md)
    spec = {"l1": 0.445, "l2": 0.355, "M11_0": 1.7277, "M11_c2": 0.1908, "M12_0": 0.0918,
            "M12_c2": 0.0954, "M22_0": 0.9184, "C11_0": 31.8192, "C11_s2": 0.0954,
            "C12_s2": 0.0954, "C21_s2": 0.3418, "C22_0": 12.578, "fc1": 1.0256, "fc2": 1.7842,
            "FP": 1.0}
    assert {k: nominal[k] for k in spec} == spec


def _declared_sources(files, kind):
    root = ET.parse(Path(files.unzipdir) / "modelDescription.xml").getroot()
    return [f.get("name") for f in root.find(kind).find("SourceFiles")]


def test_package_layout_and_declared_sources(fmu_path, fmu_files):
    with zipfile.ZipFile(fmu_path) as z:
        names = set(z.namelist())
    assert "modelDescription.xml" in names
    assert "binaries/linux64/ScaraSR800.so" in names
    assert "documentation/index.html" in names
    declared = _declared_sources(fmu_files, "CoSimulation")
    assert declared == _declared_sources(fmu_files, "ModelExchange")
    assert declared, "no source files declared"
    for name in declared:
        assert f"sources/{name}" in names, name


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_sources_rebuild_strictly_without_mutable_globals(fmu_files, tmp_path):
    """Another tool can rebuild the binary from sources/ alone, with strict warnings; the
    objects have no writable data (no global mutable state) and export only the fmi2 API."""
    src = Path(fmu_files.unzipdir) / "sources"
    objects = []
    for name in _declared_sources(fmu_files, "CoSimulation"):
        obj = tmp_path / (name + ".o")
        cmd = ["cc", "-std=c99", "-c", "-fPIC", "-O2", "-fvisibility=hidden", "-Wall", "-Wextra",
               "-Wpedantic", "-Werror", "-I", str(src), "-o", str(obj), str(src / name)]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        sections = subprocess.run(["size", "-A", str(obj)], capture_output=True, text=True).stdout
        for line in sections.splitlines():
            parts = line.split()
            if parts and parts[0] in (".data", ".bss"):
                assert int(parts[1]) == 0, f"{name} has writable {parts[0]}: {line}"
        objects.append(str(obj))
    lib = tmp_path / "ScaraSR800.so"
    proc = subprocess.run(["cc", "-shared", "-o", str(lib), *objects, "-lm"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    nm = subprocess.run(["nm", "-D", "--defined-only", str(lib)], capture_output=True, text=True)
    symbols = {line.split()[-1] for line in nm.stdout.splitlines() if line.strip()}
    assert symbols and all(s.startswith("fmi2") for s in symbols), sorted(symbols)
    assert len(symbols) == 44  # every FMI 2.0 function, nothing else
