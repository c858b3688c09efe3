"""A controller FMU in the place of a Python controller, and the controller object a run makes of any name a study takes."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from scara_cosim.control import Controller, ControllerError, is_fmu_path, make_controller
from scara_cosim.control.base import FmuLaw
from scara_cosim.fmi import ControllerDescription, ControllerFmuError, describe_controller_fmu
from scara_cosim.fmi.controller_fmu import ControllerInstance
from scara_cosim.fmi.coupling import Coupling
from scara_cosim.fmi.logged_variables import checked_log_variables
from scara_cosim.fmi.map_forms import as_variable_map
from scara_cosim.fmi.variable_map import VariableMap, VariableMapError

__all__ = ["FmuController", "controller_for_run", "checked_controller_fmu"]


class FmuController(Controller):
    """A controller FMU (FMI 2.0 or 3.0 co-simulation) that the master runs as the law.

    Its model description is checked against the controller interface
    (docs/controller-fmus.md) when it is made; each run opens an instance of its own.
    Its gains are the FMU's parameters (real, integer, Boolean or enumeration, of
    variability fixed or tunable), each checked by its type and set with its FMI call.

    Parameters
    ----------
    path : str or Path
        The FMU in this process.
    gains : mapping, optional
        Parameter start values by name: a number for a real or an integer, true, false,
        1 or 0 (or those words) for a Boolean, an item's name or value for an
        enumeration.
    name : str, optional
        How results name it (the path as the study was given it); ``path`` by default.
    variable_map : VariableMap, str or mapping, optional
        Its variables' names and units in the interface's terms
        (:func:`~scara_cosim.fmi.map_forms.as_variable_map`: ``"theta1=57.3*q1,..."``,
        an .ssd or .ssp file, or ``{"theta1": "57.3*q1"}``); docs/controller-fmus.md.
    log_variables : sequence of str, optional
        Real outputs or locals of the FMU that each run logs beside its torques (the
        signal log's columns ``controller.<name>``): one GetReal more per step when any
        is given, none otherwise.

    Raises
    ------
    ControllerFmuError
        A :class:`ValueError` naming what does not meet the interface, a map that does
        not fit it, a gain that is not one of its parameters or a value its type does not
        take, or a variable to log that it cannot log (the message lists those it can).
    """

    def __init__(self, path: str | Path, gains: Mapping[str, object] | None = None,
                 name: str | None = None, variable_map: object = None,
                 log_variables: Sequence[str] = ()) -> None:
        self.variable_map: VariableMap | None = _map(variable_map)
        self.description: ControllerDescription = describe_controller_fmu(path,
                                                                          self.variable_map)
        self.path = str(path)
        self.name = self.path if name is None else name
        self.label = self.description.model_name
        self._gains = self.description.checked_gains(gains or {})
        self.log_variables = checked_log_variables(path, log_variables, self.name)

    @property
    def coupling(self) -> Coupling | str:
        """How its torques follow its inputs (model structure): a
        :class:`~scara_cosim.fmi.coupling.Coupling`, or what each torque has when they differ."""
        return self.description.coupling

    def fmu_law(self) -> FmuLaw:
        return FmuLaw(self)

    def open(self, instance_name: str = "controller") -> ControllerInstance:
        """A new instance of the FMU (not initialised); raises ControllerFmuFailure."""
        return ControllerInstance(self.description, instance_name, shown_as=self.name)

    def parameter_values(self) -> dict[str, float | int | bool]:
        """The gains the runs set, by parameter name, as values of their types."""
        return dict(self._gains)

    def gains(self) -> dict[str, float | int | bool]:
        """Every parameter of the FMU with the value the runs use."""
        return {**dict(self.description.parameters), **self._gains}

    def torque(self, t, xc, y, r):
        raise NotImplementedError(
            f"controller FMU {self.name}: its torques come from the FMU in the master's loop "
            "(scara_cosim.sim.simulate), not from a call in Python")

    def __repr__(self) -> str:
        mapped = f", variable_map={self.variable_map.text!r}" if self.variable_map else ""
        logged = f", log_variables={self.log_variables!r}" if self.log_variables else ""
        return f"FmuController({self.path!r}, {self._gains!r}{mapped}{logged})"


def _map(value: object) -> VariableMap | None:
    """``value`` as a map, a bad one a ControllerFmuError (a ValueError)."""
    try:
        return as_variable_map(value)
    except VariableMapError as exc:
        raise ControllerFmuError(str(exc)) from None


def controller_for_run(name: str, gains: Mapping[str, object] | None = None,
                       located: str | None = None, variable_map: object = None,
                       log_variables: Sequence[str] = ()) -> Controller:
    """The controller object one run uses, of any name a study takes: a registry name, an
    import path, or a controller FMU.

    The step each run's set-up takes (a worker's task, ``run``, a spec's ``build``), not
    the builder a user calls: a law is :func:`~scara_cosim.control.registry.make_controller`'s
    (``make_controller(name, **gains)``), a controller FMU an :class:`FmuController`.

    Parameters
    ----------
    name : str
        As :func:`~scara_cosim.control.registry.make_controller` takes it, or a path
        ending in ``.fmu``.
    gains : mapping, optional
        Constructor arguments, or the FMU's parameters.
    located : str, optional
        Where the FMU ``name`` is in this process (a worker's copy); ``name`` itself when
        omitted. The controller keeps ``name`` as its name.
    variable_map : optional
        A controller FMU's variable map (:class:`FmuController`); a law takes none.
    log_variables : sequence of str, optional
        A controller FMU's variables its runs log (:class:`FmuController`); a law has
        none, and is refused any.

    Raises
    ------
    ControllerError
        A :class:`ValueError` for a name that does not resolve, bad gains, or a controller
        FMU that does not meet the interface (the message names what).
    """
    if not is_fmu_path(name):
        if variable_map:
            raise ControllerError(f"a variable map is for a controller FMU; {name!r} is a "
                                  "law, whose names are the interface's")
        if log_variables:
            raise ControllerError(f"controller {name!r} logs no variables "
                                  f"{list(log_variables)}: only a controller FMU has them")
        return make_controller(name, **dict(gains or {}))
    try:
        return FmuController(name if located is None else located, gains, name=name,
                             variable_map=variable_map, log_variables=log_variables)
    except ControllerFmuError as exc:
        raise ControllerError(str(exc)) from exc


def checked_controller_fmu(path: str, gains: Mapping[str, object],
                           description: ControllerDescription | None = None,
                           variable_map: VariableMap | None = None) -> ControllerDescription:
    """The model description of the controller FMU ``path`` under ``variable_map`` (read
    unless ``description`` is given) with ``gains`` checked against its parameters: what
    a controller FMU's :class:`FmuController` would check, without making one.

    Raises
    ------
    ControllerError
        As :func:`controller_for_run` does for a controller FMU.
    """
    try:
        found = (describe_controller_fmu(path, variable_map) if description is None
                 else description)
        found.checked_gains(gains)
    except ControllerFmuError as exc:
        raise ControllerError(str(exc)) from exc
    return found
