"""Builds the PD controller FMUs of tests/support/controller_fmu/ (FMI 2.0 and 3.0, every variant), edited copies and exported ones.

One table, :data:`VARIABLES`, gives every variable of the controller FMU; the model
descriptions of both FMI versions and of every variant (:data:`VARIANTS`) are written
from it, and the C core (controller_fmu/pd_core.h) numbers its value references in the
same order. :func:`build_controller_fmu` compiles the C sources with the system's C
compiler and zips the FMU; :func:`edited_description` copies an FMU with its
modelDescription.xml rewritten, for the tests of what an importer must refuse;
:func:`moved_binaries` copies one as if built for another platform only;
:func:`exported_controller_fmu` writes a study controller as ``scara-cosim export`` does
(a pythonfmu FMU, whose library calls back into the host's Python).
"""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path
from xml.sax.saxutils import quoteattr

__all__ = ["Variable", "VARIABLES", "TIME", "START", "INPUTS", "OUTPUTS", "PARAMETERS",
           "DEPENDENCIES", "SWITCHES", "LAW_ITEMS", "Variant", "VARIANTS", "LOGGED",
           "LOGGED_DEPENDENCIES", "FMI_VERSIONS", "BuildError", "NoCompiler",
           "c_compiler", "model_identifier", "instantiation_token", "model_description",
           "build_controller_fmu", "edited_description", "pd_law", "ControllerFmus",
           "exported_controller_fmu", "moved_binaries", "PID_VARIABLES", "PID_MODEL_NAME",
           "pid_model_description", "build_pid_controller_fmu"]

ROOT = Path(__file__).resolve().parents[2]
SOURCES = Path(__file__).with_name("controller_fmu")
FMI_HEADERS = ROOT / "fmu_src" / "fmi"
CFLAGS = ("-shared", "-fPIC", "-O2", "-ffp-contract=off", "-fvisibility=hidden",
          "-Wall", "-Wextra", "-Wpedantic", "-Werror")
FMI_VERSIONS = (2, 3)
_C_SOURCES = {2: ("pd_core.c", "pd_fmi2.c"), 3: ("pd_core.c", "pd_fmi3.c")}
_PLATFORM = {2: "linux64", 3: "x86_64-linux"}
MODEL_NAME = "PDController"


@dataclasses.dataclass(frozen=True)
class Variable:
    """One variable of the controller FMU: a Real / Float64 but for the switches."""

    name: str
    vr: int
    causality: str          # input, output, parameter (independent: FMI 3.0's time)
    variability: str        # continuous or tunable
    start: float | None     # None: no start value (the outputs, time)
    description: str
    kind: str = "real"      # real; a switch's integer, boolean or enumeration
    bounds: tuple[int, int] | None = None  # an integer's min and max


def _input(name, vr, what):
    return Variable(name, vr, "input", "continuous", 0.0, what)


def _parameter(name, vr, start, what):
    return Variable(name, vr, "parameter", "tunable", start, what)


#: Every variable but time, in the order of their value references (pd_core.h's enum).
VARIABLES = (
    _input("q1", 1, "Measured angle of joint 1"),
    _input("q2", 2, "Measured angle of joint 2"),
    _input("qd1", 3, "Measured angular velocity of joint 1"),
    _input("qd2", 4, "Measured angular velocity of joint 2"),
    _input("q1d", 5, "Reference angle of joint 1"),
    _input("q2d", 6, "Reference angle of joint 2"),
    _input("q1d_dot", 7, "Reference angular velocity of joint 1"),
    _input("q2d_dot", 8, "Reference angular velocity of joint 2"),
    Variable("tau1", 9, "output", "continuous", None, "Torque at joint 1"),
    Variable("tau2", 10, "output", "continuous", None, "Torque at joint 2"),
    _parameter("kp1", 11, 40.0, "Position gain of joint 1"),
    _parameter("kp2", 12, 40.0, "Position gain of joint 2"),
    _parameter("kv1", 13, 10.0, "Velocity gain of joint 1"),
    _parameter("kv2", 14, 10.0, "Velocity gain of joint 2"),
    _parameter("fail_at", 15, 1e300, "doStep fails from this communication point on"),
    _parameter("nan_at", 16, 1e300, "The outputs are NaN from this time on"),
)
#: The switches of the variant "switches" (pd_core.h): each turns the velocity term off,
#: mode 1 (an Integer, FMI 3.0 Int32), use_kv false (a Boolean) and law "P" (an
#: enumeration of LAW_ITEMS, set with fmi2SetInteger or fmi3SetInt64).
SWITCHES = (
    Variable("mode", 19, "parameter", "tunable", 0, "0: PD, 1: P only", "integer", (0, 1)),
    Variable("use_kv", 20, "parameter", "tunable", True, "The velocity term counts", "boolean"),
    Variable("law", 21, "parameter", "tunable", 1, "The law: PD or P", "enumeration"),
)
#: The items of the enumeration type of ``law``, (name, value, description).
LAW_ITEMS = (("PD", 1, "PD, with the velocity term"), ("P", 2, "P only"))
#: FMI 3.0's independent variable (FMI 2.0 has none declared).
TIME = Variable("time", 0, "independent", "continuous", None, "Simulation time")
START = {v.name: v.start for v in VARIABLES if v.start is not None}
INPUTS = tuple(v.name for v in VARIABLES if v.causality == "input")
OUTPUTS = tuple(v.name for v in VARIABLES if v.causality == "output")
PARAMETERS = tuple(v.name for v in VARIABLES if v.causality == "parameter")
#: The inputs each output depends on directly (feedthrough variants).
DEPENDENCIES = {"tau1": ("q1", "qd1", "q1d", "q1d_dot"), "tau2": ("q2", "qd2", "q2d", "q2d_dot")}


@dataclasses.dataclass(frozen=True)
class Variant:
    """A variant of the FMU: its compile-time defines and what its description declares."""

    name: str
    defines: tuple[str, ...]
    feedthrough: bool       # the outputs depend on the current inputs
    can_get_set_state: bool
    description: str
    directional: bool = False  # providesDirectionalDerivative(s) (FMI 2.0, 3.0)


VARIANTS = {v.name: v for v in (
    Variant("feedthrough", (), True, True, "outputs are the law of the current inputs"),
    Variant("delayed", ("PD_DELAYED",), False, True,
            "outputs are the law of the inputs set before the last doStep"),
    Variant("nostate", ("PD_NOSTATE",), True, False, "cannot get and set its FMU state"),
    Variant("noinstance", ("PD_NOINSTANCE",), True, True, "never instantiates"),
    Variant("crash", ("PD_CRASH",), True, True, "ends its host process when instantiated"),
    Variant("logformat", ("PD_LOG_FORMAT",), True, True,
            "logs each message as a printf format and its arguments (FMI 2.0)"),
    Variant("directional", ("PD_DIRECTIONAL",), True, True,
            "gives its torques' directional derivatives in its inputs",
            directional=True),
    Variant("logged", ("PD_LOGGED",), True, True,
            "declares the joint-1 errors e1 (a local) and ed1 (an output) besides the torques"),
    Variant("switches", (), True, True,
            "declares an integer, a Boolean and an enumeration parameter (SWITCHES)"),
)}
#: The variables only the variant "logged" declares (pd_core.h computes them in every one).
LOGGED = (Variable("e1", 17, "local", "continuous", None, "q1d - q1"),
          Variable("ed1", 18, "output", "continuous", None, "q1d_dot - qd1"))
#: The inputs of each of them (ed1's dependencies, an output's).
LOGGED_DEPENDENCIES = {"e1": ("q1", "q1d"), "ed1": ("qd1", "q1d_dot")}


class BuildError(RuntimeError):
    """The compiler refused the sources."""


class NoCompiler(BuildError):
    """No C compiler on PATH."""


def c_compiler() -> str | None:
    """The C compiler the FMUs are built with (cc, else gcc), or None."""
    return shutil.which("cc") or shutil.which("gcc")


def model_identifier(variant: str, fmi_version: int) -> str:
    """The modelIdentifier (and binary name) of one variant of one FMI version."""
    return f"{MODEL_NAME}_{variant}_fmi{fmi_version}"


def instantiation_token(variant: str, fmi_version: int) -> str:
    """The GUID (FMI 2.0) or instantiationToken (FMI 3.0) of one variant of one FMI version."""
    name = f"scara-cosim/tests/support/controller_fmu/{model_identifier(variant, fmi_version)}"
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, name)) + "}"


def _check(variant: str, fmi_version: int) -> Variant:
    if variant not in VARIANTS:
        raise ValueError(f"unknown variant {variant!r}: one of {', '.join(VARIANTS)}")
    if fmi_version not in FMI_VERSIONS:
        raise ValueError(f"fmi_version must be 2 or 3, not {fmi_version!r}")
    return VARIANTS[variant]


def _attributes(**attributes) -> str:
    return " ".join(f"{key}={quoteattr(str(value))}" for key, value in attributes.items()
                    if value is not None)


def _variables(variant: Variant) -> tuple[Variable, ...]:
    """The variables the variant declares, in the order of their value references."""
    return (VARIABLES + (LOGGED if variant.name == "logged" else ())
            + (SWITCHES if variant.name == "switches" else ()))


def _outputs(variant: Variant) -> tuple[str, ...]:
    return tuple(v.name for v in _variables(variant) if v.causality == "output")


def _text(value) -> str:
    """A start value as the model description writes it."""
    return str(value).lower() if isinstance(value, bool) else repr(value)


def _type_definitions(variant: Variant, fmi_version: int) -> list[str]:
    if variant.name != "switches":
        return []
    items = [f"      <Item {_attributes(name=n, value=v, description=d)}/>"
             for n, v, d in LAW_ITEMS]
    if fmi_version == 2:
        return ["  <TypeDefinitions>", '    <SimpleType name="Law">', "    <Enumeration>",
                *items, "    </Enumeration>", "    </SimpleType>", "  </TypeDefinitions>"]
    return ["  <TypeDefinitions>", '    <EnumerationType name="Law">', *items,
            "    </EnumerationType>", "  </TypeDefinitions>"]


def _bounds(v: Variable) -> dict:
    return {} if v.bounds is None else {"min": v.bounds[0], "max": v.bounds[1]}


# The element of each kind of variable, FMI 2.0 and 3.0.
_ELEMENTS = {2: {"real": "Real", "integer": "Integer", "boolean": "Boolean",
                 "enumeration": "Enumeration"},
             3: {"real": "Float64", "integer": "Int32", "boolean": "Boolean",
                 "enumeration": "Enumeration"}}


def _variable_attributes(v: Variable) -> dict:
    return {"name": v.name, "valueReference": v.vr, "causality": v.causality,
            "variability": v.variability,
            "initial": "calculated" if v.causality == "output" else None,
            "description": v.description}


def _dependencies(output: str, variant: Variant, number: Mapping[str, int]) -> dict:
    if not variant.feedthrough:
        return {"dependencies": ""}
    inputs = {**DEPENDENCIES, **LOGGED_DEPENDENCIES}[output]
    return {"dependencies": " ".join(str(number[name]) for name in inputs),
            "dependenciesKind": " ".join("dependent" for _ in inputs)}


def _header(variant: Variant, fmi_version: int) -> list[str]:
    token = "guid" if fmi_version == 2 else "instantiationToken"
    state = "canGetAndSetFMUstate" if fmi_version == 2 else "canGetAndSetFMUState"
    serialize = "canSerializeFMUstate" if fmi_version == 2 else "canSerializeFMUState"
    directional = ("providesDirectionalDerivative" if fmi_version == 2
                   else "providesDirectionalDerivatives")
    top = _attributes(fmiVersion=f"{fmi_version}.0", modelName=MODEL_NAME,
                      **{token: instantiation_token(variant.name, fmi_version)},
                      description=f"PD controller for the tests ({variant.name}: "
                                  f"{variant.description})",
                      generationTool="tests/support/controller_fmus.py")
    cosim = _attributes(modelIdentifier=model_identifier(variant.name, fmi_version),
                        canHandleVariableCommunicationStepSize="true",
                        **{state: str(variant.can_get_set_state).lower(),
                           serialize: "false"},
                        **({directional: "true"} if variant.directional else {}))
    return ['<?xml version="1.0" encoding="UTF-8"?>', f"<fmiModelDescription {top}>",
            f"  <CoSimulation {cosim}/>", *_type_definitions(variant, fmi_version),
            "  <LogCategories>",
            '    <Category name="logStatusError" description="Errors"/>',
            '    <Category name="logAll" description="Everything else"/>',
            "  </LogCategories>",
            '  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>']


def _fmi2_description(variant: Variant) -> str:
    lines = _header(variant, 2) + ["  <ModelVariables>"]
    variables = _variables(variant)
    for v in variables:
        start = None if v.start is None else _text(v.start)
        declared = "Law" if v.kind == "enumeration" else None
        lines += [f"    <ScalarVariable {_attributes(**_variable_attributes(v))}>",
                  f"      <{_ELEMENTS[2][v.kind]} "
                  f"{_attributes(declaredType=declared, **_bounds(v), start=start)}/>"
                  .replace(" />", "/>"),
                  "    </ScalarVariable>"]
    index = {v.name: i for i, v in enumerate(variables, start=1)}
    lines += ["  </ModelVariables>", "  <ModelStructure>", "    <Outputs>"]
    lines += [f"      <Unknown {_attributes(index=index[o], **_dependencies(o, variant, index))}/>"
              for o in _outputs(variant)]
    lines += ["    </Outputs>", "    <InitialUnknowns>"]
    lines += [f"      <Unknown index=\"{index[o]}\"/>" for o in _outputs(variant)]
    lines += ["    </InitialUnknowns>", "  </ModelStructure>", "</fmiModelDescription>", ""]
    return "\n".join(lines)


def _fmi3_description(variant: Variant) -> str:
    lines = _header(variant, 3) + ["  <ModelVariables>"]
    for v in (TIME, *_variables(variant)):
        start = None if v.start is None else _text(v.start)
        declared = "Law" if v.kind == "enumeration" else None
        lines.append(f"    <{_ELEMENTS[3][v.kind]} "
                     f"{_attributes(**_variable_attributes(v), declaredType=declared, **_bounds(v))} "
                     f"{_attributes(start=start)}".rstrip() + "/>")
    vr = {v.name: v.vr for v in _variables(variant)}
    lines += ["  </ModelVariables>", "  <ModelStructure>"]
    lines += [f"    <Output {_attributes(valueReference=vr[o], **_dependencies(o, variant, vr))}/>"
              for o in _outputs(variant)]
    lines += [f"    <InitialUnknown valueReference=\"{vr[o]}\"/>" for o in _outputs(variant)]
    lines += ["  </ModelStructure>", "</fmiModelDescription>", ""]
    return "\n".join(lines)


def model_description(variant: str = "feedthrough", fmi_version: int = 2) -> str:
    """The modelDescription.xml text of one variant of one FMI version."""
    spec = _check(variant, fmi_version)
    return _fmi2_description(spec) if fmi_version == 2 else _fmi3_description(spec)


def _compile(spec: Variant, fmi_version: int, binary: Path) -> None:
    cc = c_compiler()
    if cc is None:
        raise NoCompiler("no C compiler (cc or gcc) on PATH")
    command = [cc, *CFLAGS, f"-I{FMI_HEADERS}", f"-I{SOURCES}",
               *(f"-D{define}" for define in spec.defines),
               f'-DPD_TOKEN="{instantiation_token(spec.name, fmi_version)}"',
               "-o", str(binary), *(str(SOURCES / name) for name in _C_SOURCES[fmi_version])]
    proc = subprocess.run(command, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise BuildError(f"{' '.join(command)}\n{proc.stdout}{proc.stderr}")


def build_controller_fmu(folder, variant: str = "feedthrough", fmi_version: int = 2) -> Path:
    """Compile and zip one variant of the PD controller FMU into ``folder``.

    Returns ``folder/<modelIdentifier>.fmu`` (the file is replaced if it exists). Raises
    :class:`NoCompiler` without a C compiler, :class:`BuildError` if compiling fails,
    ValueError for an unknown variant or FMI version.
    """
    spec = _check(variant, fmi_version)
    identifier = model_identifier(variant, fmi_version)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    fmu = folder / f"{identifier}.fmu"
    with tempfile.TemporaryDirectory(prefix="controller_fmu_") as scratch:
        binary = Path(scratch) / f"{identifier}.so"
        _compile(spec, fmi_version, binary)
        with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("modelDescription.xml", model_description(variant, fmi_version))
            zf.write(binary, f"binaries/{_PLATFORM[fmi_version]}/{identifier}.so")
    return fmu


def edited_description(fmu, folder, edit: Callable[[str], str], name: str | None = None) -> Path:
    """Copy ``fmu`` into ``folder`` with its modelDescription.xml text replaced by
    ``edit(text)``; every other file is copied as it is.

    The copy is ``folder/name`` (``name`` defaults to the FMU's file name); it must not be
    the FMU itself. Raises ValueError if ``edit`` leaves the text unchanged (an edit whose
    pattern no longer matches would otherwise test the unedited FMU).
    """
    fmu = Path(fmu)
    target = Path(folder) / (name or fmu.name)
    if target.resolve() == fmu.resolve():
        raise ValueError(f"the edited copy would overwrite {fmu}: give another folder or name")
    target.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(fmu) as source, \
            zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as copy:
        for info in source.infolist():
            data = source.read(info)
            if info.filename == "modelDescription.xml":
                text = data.decode("utf-8")
                edited = edit(text)
                if edited == text:
                    raise ValueError("the edit left modelDescription.xml unchanged")
                data = edited.encode("utf-8")
            copy.writestr(info, data)
    return target


def moved_binaries(fmu, folder, platform: str) -> Path:
    """Copy ``fmu`` into ``folder`` with its binaries for this platform moved to
    ``binaries/<platform>/`` (an FMU built for another platform only)."""
    fmu = Path(fmu)
    target = Path(folder) / fmu.name
    if target.resolve() == fmu.resolve():
        raise ValueError(f"the copy would overwrite {fmu}: give another folder")
    target.parent.mkdir(parents=True, exist_ok=True)
    moved = 0
    with zipfile.ZipFile(fmu) as source, \
            zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as copy:
        for info in source.infolist():
            name = info.filename
            for own in _PLATFORM.values():
                if name.startswith(f"binaries/{own}/"):
                    name = f"binaries/{platform}/" + name[len(f"binaries/{own}/"):]
                    moved += 1
            copy.writestr(name, source.read(info))
    if not moved:
        raise ValueError(f"{fmu} has no binaries for this platform to move")
    return target


def pd_law(values: Mapping[str, float]) -> tuple[float, float]:
    """The FMU's law in Python, in the same operation order: ``values`` holds inputs and
    parameters by name, any missing one at its start value."""
    v = {**START, **values}
    tau1 = v["kv1"] * (v["q1d_dot"] - v["qd1"]) + v["kp1"] * (v["q1d"] - v["q1"])
    tau2 = v["kv2"] * (v["q2d_dot"] - v["qd2"]) + v["kp2"] * (v["q2d"] - v["q2"])
    return tau1, tau2


class ControllerFmus:
    """The PD controller FMUs of a session: each (variant, FMI version) is built into
    ``folder`` on its first request and its path returned from then on."""

    def __init__(self, folder) -> None:
        self.folder = Path(folder)
        self._built: dict[tuple[str, int], Path] = {}

    def __call__(self, variant: str = "feedthrough", fmi_version: int = 2) -> Path:
        key = (variant, fmi_version)
        if key not in self._built:
            self._built[key] = build_controller_fmu(self.folder, variant, fmi_version)
        return self._built[key]


def exported_controller_fmu(folder, key: str) -> Path:
    """The study controller ``key`` exported as a pythonfmu FMU, ``folder/<key>.fmu``, as
    ``scara-cosim export controller KEY`` writes it."""
    from scara_cosim.app import controller_spec, export_controller

    return export_controller(controller_spec(key), Path(folder) / f"{key}.fmu")


#: The PI-D controller FMU's variables (controller_fmu/pid_fmi2.c's enum): the PD's
#: inputs and outputs, its gains and ki1, ki2, and the two integrals as local variables.
PID_VARIABLES = (
    *VARIABLES[:14],
    _parameter("ki1", 15, 20.0, "Integral gain of joint 1"),
    _parameter("ki2", 16, 20.0, "Integral gain of joint 2"),
    Variable("z1", 17, "local", "continuous", None, "Integral of the angle error of joint 1"),
    Variable("z2", 18, "local", "continuous", None, "Integral of the angle error of joint 2"),
)
PID_MODEL_NAME = "PIDController"
_PID_IDENTIFIER = "PIDController_fmi2"


def pid_model_description() -> str:
    """The PI-D FMU's modelDescription.xml (FMI 2.0 co-simulation, canGetAndSetFMUstate,
    no directional derivatives, torques depending on the same inputs as the PD's)."""
    top = _attributes(fmiVersion="2.0", modelName=PID_MODEL_NAME,
                      guid=instantiation_token("pid", 2),
                      description="PI-D controller for the tests: tau = kv ed + kp e + ki z, "
                                  "z' = e by forward Euler over each step",
                      generationTool="tests/support/controller_fmus.py")
    cosim = _attributes(modelIdentifier=_PID_IDENTIFIER,
                        canHandleVariableCommunicationStepSize="true",
                        canGetAndSetFMUstate="true", canSerializeFMUstate="false")
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', f"<fmiModelDescription {top}>",
             f"  <CoSimulation {cosim}/>", '  <DefaultExperiment stepSize="0.001"/>',
             "  <ModelVariables>"]
    for v in PID_VARIABLES:
        attributes = _variable_attributes(v)
        if v.causality == "local":
            attributes["initial"] = "exact"
        start = "" if v.start is None and v.causality != "local" else \
            f" start={quoteattr(repr(v.start or 0.0))}"
        lines += [f"    <ScalarVariable {_attributes(**attributes)}>",
                  f"      <Real{start}/>", "    </ScalarVariable>"]
    index = {v.name: i for i, v in enumerate(PID_VARIABLES, start=1)}
    variant = VARIANTS["feedthrough"]
    lines += ["  </ModelVariables>", "  <ModelStructure>", "    <Outputs>"]
    lines += [f"      <Unknown {_attributes(index=index[o], **_dependencies(o, variant, index))}/>"
              for o in OUTPUTS]
    lines += ["    </Outputs>", "    <InitialUnknowns>"]
    lines += [f"      <Unknown index=\"{index[o]}\"/>" for o in OUTPUTS]
    lines += ["    </InitialUnknowns>", "  </ModelStructure>", "</fmiModelDescription>", ""]
    return "\n".join(lines)


def build_pid_controller_fmu(folder) -> Path:
    """Compile and zip the PI-D controller FMU (controller_fmu/pid_fmi2.c) into
    ``folder/PIDController_fmi2.fmu``; raises as :func:`build_controller_fmu`."""
    cc = c_compiler()
    if cc is None:
        raise NoCompiler("no C compiler (cc or gcc) on PATH")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    fmu = folder / f"{_PID_IDENTIFIER}.fmu"
    with tempfile.TemporaryDirectory(prefix="controller_fmu_") as scratch:
        binary = Path(scratch) / f"{_PID_IDENTIFIER}.so"
        command = [cc, *CFLAGS, f"-I{FMI_HEADERS}",
                   f'-DPID_TOKEN="{instantiation_token("pid", 2)}"', "-o", str(binary),
                   str(SOURCES / "pid_fmi2.c")]
        proc = subprocess.run(command, capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            raise BuildError(f"{' '.join(command)}\n{proc.stdout}{proc.stderr}")
        with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("modelDescription.xml", pid_model_description())
            zf.write(binary, f"binaries/{_PLATFORM[2]}/{_PID_IDENTIFIER}.so")
    return fmu
