"""A controller FMU (FMI 2.0 or 3.0 co-simulation): its model description checked against the interface, its instances."""

from __future__ import annotations

import ctypes
import dataclasses
import functools
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

import fmpy
from fmpy.fmi1 import FMICallException

from scara_cosim.model.controller_interface import CONTROLLER_OUTPUT_NAMES

from .controller_parameters import ParameterType, parameter_type, start_value
from .coupling import Coupling
from .instance import _PLATFORM_FOLDERS, FmuInstance
from .library import RawStepFunctions, raw_step_functions, step_library
from .variable_map import VariableMap, VariableMapError, Wiring, wire

__all__ = ["ControllerFmuError", "ControllerFmuFailure", "ControllerDescription",
           "describe_controller_fmu", "controller_model_name", "ControllerCalls", "ControllerBinding",
           "ControllerInstance"]

_INTERFACE = "docs/controller-fmus.md"
_REAL_TYPES = ("Real", "Float64")
_SIGNAL_VARIABILITIES = ("continuous", "discrete")
_PARAMETER_VARIABILITIES = ("fixed", "tunable")
# FMI's standard categories of error messages (FMI 2.0, 2.2.4; FMI 3.0 keeps them): an
# FMU instantiated with loggingOn false may log nothing until they are on (pythonfmu's
# FMUs), and the reason a parameter value is refused is such a message.
_ERROR_CATEGORIES = ("logStatusError", "logStatusFatal")


class ControllerFmuError(ValueError):
    """A controller FMU that does not meet the controller interface, or a gain it does
    not have; the message names the variable and what the interface accepts."""


class ControllerFmuFailure(RuntimeError):
    """An instance of a controller FMU that could not be made or initialised."""


@dataclasses.dataclass(frozen=True)
class ControllerDescription:
    """What the master needs to know of a controller FMU, read from its model description.

    Attributes
    ----------
    path : str
    fmi_version : int
        2 or 3.
    model_name : str
    inputs : tuple of str
        Its inputs, by its own names, in model-description order.
    parameters : tuple of (name, start) pairs
        Its parameters of variability fixed or tunable (its gains and mode switches),
        with their start values: a float for a real, an int for an integer or an
        enumeration, a bool for a Boolean.
    feedthrough : tuple of 2 bool
        Whether tau1 and tau2 depend directly on its inputs (model structure; an output
        without a dependency list depends on all of them).
    can_snapshot : bool
        canGetAndSetFMUstate.
    wiring : Wiring
        What each input gets and where tau1, tau2 come from
        (:mod:`.variable_map`); every name its own without a map.
    variable_map : VariableMap or None
        The map it was checked with.
    parameter_types : tuple of (name, ParameterType) pairs
        What each of ``parameters`` takes, and the FMI call that sets it.
    """

    path: str
    fmi_version: int
    model_name: str
    inputs: tuple[str, ...]
    parameters: tuple[tuple[str, float | int | bool], ...]
    feedthrough: tuple[bool, bool]
    can_snapshot: bool
    wiring: Wiring | None = None
    variable_map: VariableMap | None = None
    parameter_types: tuple[tuple[str, ParameterType], ...] = ()

    @property
    def coupling(self) -> Coupling | str:
        """Its :class:`Coupling`, or what each torque has when they differ ("tau1 direct,
        tau2 one-step delay")."""
        kinds = [Coupling.DIRECT if f else Coupling.DELAYED for f in self.feedthrough]
        if len(set(kinds)) == 1:
            return kinds[0]
        return ", ".join(f"{n} {k.value}" for n, k in zip(CONTROLLER_OUTPUT_NAMES, kinds))

    def parameter_type(self, name: str) -> ParameterType:
        """What its parameter ``name`` takes (a real when the description does not say)."""
        return dict(self.parameter_types).get(name, ParameterType("Real"))

    def checked_gains(self, gains: Mapping[str, object]) -> dict[str, float | int | bool]:
        """``gains`` as parameter values of their types (a float, an int, a bool); raises
        ControllerFmuError naming a bad one, its value and what it takes."""
        known = dict(self.parameters)
        out = {}
        for name, value in gains.items():
            if name not in known:
                raise ControllerFmuError(
                    f"controller FMU {self.path}: no parameter {name!r}; its parameters "
                    f"are {sorted(known)}")
            kind = self.parameter_type(name)
            try:
                out[name] = kind.value(value)
            except ValueError as exc:
                raise ControllerFmuError(
                    f"controller FMU {self.path}: parameter {name}={value!r} is not valid: "
                    f"{name} ({kind.type}) {exc}") from None
        return out


def _refuse(path, text: str) -> ControllerFmuError:
    return ControllerFmuError(f"controller FMU {path}: {text} ({_INTERFACE})")


def _check_signal(path, var, causality: str) -> None:
    if var.causality != causality:
        raise _refuse(path, f"variable {var.name!r} has causality {var.causality!r}; the "
                            f"controller's torques {list(CONTROLLER_OUTPUT_NAMES)} must be "
                            f"outputs")
    if var.type not in _REAL_TYPES:
        raise _refuse(path, f"{causality} {var.name!r} is of type {var.type}, not a real")
    if var.variability not in _SIGNAL_VARIABILITIES:
        raise _refuse(path, f"{causality} {var.name!r} has variability {var.variability!r}; "
                            f"an {causality} of the interface is continuous or discrete")
    if getattr(var, "dimensions", None):
        raise _refuse(path, f"{causality} {var.name!r} is an array; the interface has scalars")


def _feedthrough(md, var) -> bool:
    unknown = next((u for u in md.outputs if u.variable is var), None)
    deps = None if unknown is None else unknown.dependencies
    return deps is None or any(d.causality == "input" for d in deps)


def _read(path: str, validate: bool):
    try:
        return fmpy.read_model_description(path, validate=validate)
    except Exception as exc:  # fmpy's reader raises several kinds on a bad archive
        what = "is not valid" if validate else "cannot be read"
        raise ControllerFmuError(f"controller FMU {path}: its model description {what}: "
                                 f"{exc}") from None


def _root(path: str) -> ET.Element:
    """The root element of the archive's model description, unchecked."""
    try:
        with zipfile.ZipFile(path) as archive:
            return ET.fromstring(archive.read("modelDescription.xml"))
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError) as exc:
        raise ControllerFmuError(f"controller FMU {path}: its model description cannot be "
                                 f"read: {exc}") from None


def _fmi_version(path: str) -> str:
    """The fmiVersion of the archive's model description, read before fmpy parses it as
    that version."""
    return str(_root(path).get("fmiVersion"))


def controller_model_name(path: str | Path) -> str:
    """The modelName of a controller FMU's model description, read without checking it
    against the interface (which may need its variable map): what names its files.

    Raises
    ------
    ControllerFmuError
        If the archive or its model description cannot be read.
    """
    return str(_root(str(path)).get("modelName"))


def _check_binary(path: str, version: int, identifier: str) -> None:
    """Refuse an FMU without a library for this platform, naming the platforms it has."""
    wanted = f"binaries/{_PLATFORM_FOLDERS[version]}/{identifier}{fmpy.sharedLibraryExtension}"
    with zipfile.ZipFile(path) as archive:
        names = archive.namelist()
    if wanted in names:
        return
    platforms = sorted({name.split("/")[1] for name in names
                        if name.startswith("binaries/") and name.count("/") >= 2
                        and not name.endswith("/")})
    has = (f"its binaries are for {', '.join(platforms)}" if platforms
           else "it has no binaries")
    if any(name.startswith("sources/") for name in names):
        has += " (and sources, which are not compiled here)"
    raise _refuse(path, f"it has no binary for this platform ({wanted}); {has}")


def _wiring(path: str, md, variable_map: VariableMap | None) -> Wiring:
    names = [v.name for v in md.modelVariables]
    try:
        return wire(variable_map, [v.name for v in md.modelVariables if v.causality == "input"],
                    [n for n, v in zip(names, md.modelVariables) if v.causality == "output"])
    except VariableMapError as exc:
        where = f" (in {variable_map.origin})" if variable_map and variable_map.origin else ""
        raise _refuse(path, f"{exc}{where}") from None


def _start(path: str, var, kind: ParameterType):
    try:
        return start_value(kind, var.start)
    except ValueError as exc:
        raise _refuse(path, f"parameter {var.name!r} has the start value {var.start!r}, "
                            f"which is not of its type: {var.type} {exc}") from None


@functools.lru_cache(maxsize=32)
def _describe(path: str, mtime: float,
              variable_map: VariableMap | None = None) -> ControllerDescription:
    version = _fmi_version(path)
    if version.split(".")[0] not in ("2", "3"):
        raise _refuse(path, f"FMI {version} is not supported; a controller FMU is FMI 2.0 or 3.0")
    # the interface's own checks first, for their messages; then the standard's
    md = _read(path, validate=False)
    if md.coSimulation is None:
        raise _refuse(path, "it is not a co-simulation FMU (its model description has no "
                            "CoSimulation element)")
    _check_binary(path, int(version.split(".")[0]), md.coSimulation.modelIdentifier)
    by_name = {v.name: v for v in md.modelVariables}
    inputs = [v for v in md.modelVariables if v.causality == "input"]
    for name in CONTROLLER_OUTPUT_NAMES:  # a torque the FMU declares with another causality
        if variable_map is None and name in by_name and by_name[name].causality != "input":
            _check_signal(path, by_name[name], "output")
    wiring = _wiring(path, md, variable_map)  # names the unknown input, the missing torque
    for var in inputs:
        _check_signal(path, var, "input")
    torques = [by_name[name] for name in wiring.output_names]
    for var in torques:
        _check_signal(path, var, "output")
    _read(path, validate=True)
    typed = [(v, parameter_type(v)) for v in md.modelVariables if v.causality == "parameter"
             and v.variability in _PARAMETER_VARIABILITIES]
    typed = [(v, kind) for v, kind in typed if kind is not None]
    parameters = tuple((v.name, _start(path, v, kind)) for v, kind in typed)
    return ControllerDescription(
        path=path, fmi_version=int(version.split(".")[0]), model_name=str(md.modelName),
        inputs=tuple(v.name for v in inputs), parameters=parameters,
        feedthrough=tuple(_feedthrough(md, v) for v in torques),
        can_snapshot=bool(md.coSimulation.canGetAndSetFMUstate), wiring=wiring,
        variable_map=variable_map, parameter_types=tuple((v.name, kind) for v, kind in typed))


def describe_controller_fmu(path: str | Path,
                            variable_map: VariableMap | None = None) -> ControllerDescription:
    """Read and check a controller FMU's model description (cached per file, mtime and map).

    ``variable_map`` gives its variables the interface's names (docs/controller-fmus.md);
    without it the FMU's own names must be the interface's.

    Raises
    ------
    ControllerFmuError
        For a missing file, an FMI version other than 2.0 or 3.0, an FMU without
        co-simulation or without a binary for this platform (naming the platforms it
        has), an input outside :data:`CONTROLLER_INPUT_NAMES` that the map does not
        name, a missing torque output, a map that does not fit its variables
        (:func:`~.variable_map.wire`), or a torque or input of the wrong causality, type
        or variability; the message names the variable and the accepted names.
    """
    file = Path(path)
    try:
        mtime = file.stat().st_mtime
    except OSError as exc:
        raise ControllerFmuError(f"controller FMU {str(path)!r} cannot be read: "
                                 f"{exc.strerror}") from None
    return _describe(str(file.resolve()), mtime, variable_map or None)


class ControllerCalls(NamedTuple):
    """A controller instance's calls of one communication step; each returns the status.

    Attributes
    ----------
    write_inputs : callable ``() -> int``
        SetReal (SetFloat64) of its inputs from :attr:`ControllerInstance.inputs`.
    read_outputs : callable ``() -> int``
        GetReal (GetFloat64) of tau1, tau2 into :attr:`ControllerInstance.outputs`.
    do_step : callable ``(t, dt) -> int``
    """

    write_inputs: Callable[[], int]
    read_outputs: Callable[[], int]
    do_step: Callable[[float, float], int]


class ControllerBinding(NamedTuple):
    """One controller instance as a compiled loop calls it (as
    :class:`~.co_simulation.CompiledBinding` for the plant).

    Attributes
    ----------
    functions : RawStepFunctions
    component : int
    vr_in, vr_out : tuple of int
        Value references of its declared inputs and of tau1, tau2.
    step_outputs : tuple of 4 int
        FMI 3.0 only (zeros for 2.0): where its doStep writes its flags and last time.
    """

    functions: RawStepFunctions
    component: int
    vr_in: tuple[int, ...]
    vr_out: tuple[int, ...]
    step_outputs: tuple[int, int, int, int]


class ControllerInstance(FmuInstance):
    """One instance of a controller FMU, in the shapes of :class:`~.co_simulation.Plant`.

    Parameters
    ----------
    description : ControllerDescription
    instance_name : str
    shown_as : str, optional
        How messages name the FMU (the path the study was given; a worker's copy lives
        elsewhere); ``description.path`` by default.

    Attributes
    ----------
    inputs : C buffer of floats
        The values of ``description.inputs`` the next ``write_inputs`` sends.
    outputs : C buffer of 2 floats
        tau1, tau2 as of the last ``read_outputs``.
    fmi_names : dict
        The C functions of the step calls (``"get"``, ``"set"``, ``"step"``).

    Raises
    ------
    ControllerFmuFailure
        If the FMU's library does not load or its instantiate fails (with its log).
    """

    error = ControllerFmuFailure  # what its failed state and reset calls raise

    def __init__(self, description: ControllerDescription, instance_name: str = "controller",
                 shown_as: str | None = None) -> None:
        self.description = description
        self.shown_as = description.path if shown_as is None else shown_as
        self.messages = []
        self._fmu = None
        try:
            super().__init__(description.path, instance_name, "cs")
        except Exception as exc:  # fmpy raises a bare Exception for a NULL instance
            raise ControllerFmuFailure(self._failure(
                f"the controller FMU {self.shown_as} could not be instantiated: "
                f"{exc}")) from None
        self._log_errors()
        self._lib = step_library(self.library_path, self.fmi_version)
        self._component = ctypes.c_void_p(self._fmu.component)
        self.fmi_names = {what: self.c_name(what) for what in ("get", "set", "step")}
        if self.fmi_version == 3:  # the step's output buffers stay with the function
            self._do_step, _ = self._lib.step_function(self._component)
        else:
            self._do_step = functools.partial(self._lib.do_step, self._component)
        vr = [self.value_reference(n) for n in description.inputs]
        self._vr_in = (ctypes.c_uint * max(1, len(vr)))(*vr)
        self._vr_out = (ctypes.c_uint * 2)(*(self.value_reference(n)
                                             for n in description.wiring.output_names))
        self.inputs = (ctypes.c_double * max(1, len(vr)))()
        self.outputs = (ctypes.c_double * 2)()

    def _log_errors(self) -> None:
        """Turn on the standard error categories the FMU declares, so that its reasons reach
        :attr:`messages`; an FMU that refuses this logs as it would have."""
        declared = [c.name for c in self.model_description.logCategories
                    if c.name in _ERROR_CATEGORIES]
        if declared:
            try:
                self._fmu.setDebugLogging(True, declared)
            except FMICallException:
                pass

    def step_calls(self) -> ControllerCalls:
        """The calls of one step, with every argument but the time bound."""
        lib, comp, n_in = self._lib, self._component, len(self.description.inputs)
        return ControllerCalls(
            write_inputs=functools.partial(lib.set_real, comp, self._vr_in, n_in, self.inputs),
            read_outputs=functools.partial(lib.get_real, comp, self._vr_out, 2, self.outputs),
            do_step=self._do_step)

    def reader(self, names: Sequence[str]) -> tuple[Callable[[], int], ctypes.Array,
                                                    tuple[int, ...]]:
        """GetReal (GetFloat64) of the variables ``names`` into a buffer of their own, for
        a run that logs them: the call (returns the status), the buffer, and the value
        references (the compiled loop's)."""
        vrs = tuple(self.value_reference(n) for n in names)
        refs = (ctypes.c_uint * max(1, len(vrs)))(*vrs)
        values = (ctypes.c_double * max(1, len(vrs)))()
        call = functools.partial(self._lib.get_real, self._component, refs, len(vrs), values)
        return call, values, vrs

    def compiled_binding(self) -> ControllerBinding:
        """Its step calls' C functions and addresses, for the compiled loop."""
        outputs = (0, 0, 0, 0)
        if self.fmi_version == 3:
            flags, last = self._do_step.outputs
            outputs = (*(ctypes.addressof(f) for f in flags), ctypes.addressof(last))
        n_in = len(self.description.inputs)
        return ControllerBinding(raw_step_functions(self.library_path, self.fmi_version),
                                 int(self._component.value), tuple(self._vr_in)[:n_in],
                                 tuple(self._vr_out), outputs)

    def initialize(self, gains: Mapping[str, float], start_time: float = 0.0) -> None:
        """Set the gains (parameter start values) and initialise at ``start_time``.

        Raises
        ------
        ControllerFmuFailure
            If the FMU rejects a value or its initialisation fails (with its log).
        """
        try:
            if self._initialized:
                self._fmi("reset")
            for name, value in gains.items():
                # the call of its type: fmi2SetInteger, fmi3SetBoolean, ... (a real's SetReal)
                kind = self.description.parameter_type(name)
                setter = getattr(self._fmu, kind.setter(self.fmi_version))
                setter([self.value_reference(name)], [value])
            self._initialise(start_time)
        except FMICallException as exc:
            raise ControllerFmuFailure(self._failure(
                f"the controller FMU {self.shown_as} failed to initialise: "
                f"{exc}")) from None
        self._initialized = True
