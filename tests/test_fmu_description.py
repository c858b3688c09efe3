"""Both FMUs as packages: standard checkers, one source for every variable, shipped sources."""

import shutil
import subprocess
import sys
import zipfile
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from fmpy.validation import validate_fmu

from support import fmu_util
from support import pe_image
from support.fmi_functions import FMI2_FUNCTIONS, FMI3_FUNCTIONS
from scara_cosim.model.parameters import nominal_parameters, plant_variables

EXPECTED_UNITS = {
    "tau1": "N.m", "tau2": "N.m", "q1": "rad", "q2": "rad", "qd1": "rad/s", "qd2": "rad/s",
    "x": "m", "y": "m", "FP": "1", "t_perturb": "s",
}


FUNCTIONS = {2: FMI2_FUNCTIONS, 3: FMI3_FUNCTIONS}
# The FMI 3.0 FMU's variables beyond plant_variables.toml, with value references after its own.
FMI3_EXTRA = {"time": "independent", "z1": "local", "z2": "local"}


def test_fmpy_validate_finds_no_problem(any_fmu_path):
    assert validate_fmu(str(any_fmu_path)) == []


def test_fmu_manipulation_toolbox_check_passes(any_fmu_path, any_fmu_files):
    fmutool = Path(sys.executable).parent / "fmutool"
    proc = subprocess.run([str(fmutool), "-input", str(any_fmu_path), "-check"],
                          capture_output=True, text=True, timeout=120)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert f"seems to be compliant with FMI-{any_fmu_files.version}.0" in out, out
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


def test_fmi3_interface_adds_time_and_event_indicators(fmi3_files):
    md = fmi3_files.md
    assert md.fmiVersion == "3.0"
    assert md.coSimulation.modelIdentifier == md.modelExchange.modelIdentifier == "ScaraSR800"
    # the capability flags as FMI 3.0 spells them (fmpy 0.3 maps them onto FMI 2.0 names
    # and drops providesDirectionalDerivatives), read from the file itself
    root = ET.parse(Path(fmi3_files.unzipdir) / "modelDescription.xml").getroot()
    for kind in ("CoSimulation", "ModelExchange"):
        flags = root.find(kind).attrib
        for flag in ("canGetAndSetFMUState", "canSerializeFMUState",
                     "providesDirectionalDerivatives"):
            assert flags[flag] == "true", (kind, flag)
    assert root.find("CoSimulation").get("canHandleVariableCommunicationStepSize") == "true"
    assert not md.coSimulation.hasEventMode
    extra = md.modelVariables[len(plant_variables()):]
    assert {v.name: v.causality for v in extra} == FMI3_EXTRA
    assert [v.valueReference for v in extra] == [30, 31, 32]
    assert [e.variable.name for e in md.eventIndicators] == ["z1", "z2"]
    assert [d.variable.name for d in md.derivatives] == [
        "der(q1)", "der(q2)", "der(qd1)", "der(qd2)"]
    assert [d.variable.derivative.name for d in md.derivatives] == ["q1", "q2", "qd1", "qd2"]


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


def test_model_description_c_and_python_agree(any_fmu_files):
    python_vars = plant_variables()
    md_vars = any_fmu_files.md.modelVariables
    if any_fmu_files.version == 3:
        assert [v.name for v in md_vars[len(python_vars):]] == list(FMI3_EXTRA)
        md_vars = md_vars[:len(python_vars)]
    assert [v.name for v in md_vars] == [v.name for v in python_vars]
    c_values = _c_start_values(any_fmu_files)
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


def _declared_sources(files, kind="CoSimulation"):
    """FMI 2.0 lists the sources per interface in modelDescription.xml, FMI 3.0 in
    sources/buildDescription.xml."""
    if files.version == 3:
        root = ET.parse(Path(files.unzipdir) / "sources" / "buildDescription.xml").getroot()
        return [f.get("name") for f in root.iter("SourceFile")]
    root = ET.parse(Path(files.unzipdir) / "modelDescription.xml").getroot()
    return [f.get("name") for f in root.find(kind).find("SourceFiles")]


LINUX_BINARY = {2: "binaries/linux64/ScaraSR800.so", 3: "binaries/x86_64-linux/ScaraSR800.so"}


def test_package_layout_and_declared_sources(any_fmu_path, any_fmu_files):
    with zipfile.ZipFile(any_fmu_path) as z:
        names = set(z.namelist())
    assert "modelDescription.xml" in names
    assert LINUX_BINARY[any_fmu_files.version] in names
    assert "documentation/index.html" in names
    declared = _declared_sources(any_fmu_files)
    if any_fmu_files.version == 2:
        assert declared == _declared_sources(any_fmu_files, "ModelExchange")
    assert declared, "no source files declared"
    # the same model and instance layer in both, and only the version's own entry points
    assert f"fmi{any_fmu_files.version}_functions.c" in declared
    assert not any(n.startswith(f"fmi{5 - any_fmu_files.version}") for n in names), names
    for name in declared:
        assert f"sources/{name}" in names, name


# How another tool rebuilds the binary from sources/: compiler, its size tool, flags, library.
REBUILDS = {
    "linux64": ("cc", "size", ("-fPIC", "-fvisibility=hidden"), ("-lm",), "ScaraSR800.so"),
    "win64": ("x86_64-w64-mingw32-gcc", "x86_64-w64-mingw32-size",
              ("-D__USE_MINGW_ANSI_STDIO=1",), ("-static-libgcc",), "ScaraSR800.dll"),
}


def _exported_names(lib: Path, platform: str) -> set[str]:
    if platform == "win64":
        return set(pe_image.read_pe(lib).exports)
    nm = subprocess.run(["nm", "-D", "--defined-only", str(lib)], capture_output=True, text=True)
    return {line.split()[-1] for line in nm.stdout.splitlines() if line.strip()}


@pytest.mark.parametrize("platform", REBUILDS)
def test_sources_rebuild_strictly_without_mutable_globals(any_fmu_files, tmp_path, platform):
    """Another tool can rebuild the binary from sources/ alone, with strict warnings; the
    objects have no writable data (no global mutable state) and export only the FMI API."""
    cc, size, cflags, ldflags, lib_name = REBUILDS[platform]
    if shutil.which(cc) is None or shutil.which(size) is None:
        pytest.skip(f"no {cc} or {size}")
    src = Path(any_fmu_files.unzipdir) / "sources"
    objects = []
    for name in _declared_sources(any_fmu_files):
        obj = tmp_path / (name + ".o")
        cmd = [cc, "-std=c99", "-c", "-O2", *cflags, "-Wall", "-Wextra", "-Wpedantic",
               "-Werror", "-I", str(src), "-o", str(obj), str(src / name)]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        sections = subprocess.run([size, "-A", str(obj)], capture_output=True, text=True).stdout
        for line in sections.splitlines():
            parts = line.split()
            if parts and parts[0].split("$")[0] in (".data", ".bss"):
                assert int(parts[1]) == 0, f"{name} has writable {parts[0]}: {line}"
        objects.append(str(obj))
    lib = tmp_path / lib_name
    proc = subprocess.run([cc, "-shared", "-o", str(lib), *objects, *ldflags],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    symbols = _exported_names(lib, platform)
    expected = FUNCTIONS[any_fmu_files.version]
    # every function of the FMU's FMI version, nothing else
    assert symbols == expected, sorted(symbols ^ expected)
