"""The plant's variables and nominal parameters, read from the one source plant_variables.toml."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from functools import lru_cache
from importlib import resources
from typing import TYPE_CHECKING

__all__ = [
    "Variable",
    "PlantParameters",
    "ParameterError",
    "plant_variables",
    "parameter_variables",
    "check_parameter",
    "nominal_parameters",
    "model_info",
    "INPUT_NAMES",
    "OUTPUT_NAMES",
    "STATE_NAMES",
]

_SOURCE = "plant_variables.toml"


@dataclasses.dataclass(frozen=True)
class Variable:
    """One FMU variable as written in ``plant_variables.toml``.

    Attributes
    ----------
    name, causality, variability, unit, description : str
        As in the FMI 2.0 modelDescription.
    value_reference : int
        Position of the variable in the source file (the FMI value reference).
    start : float or None
        Default value; ``None`` for calculated variables.
    state : bool
        True for the four continuous states.
    derivative_of : str or None
        For ``der(...)`` variables, the state they are the derivative of.
    min, min_exclusive : float or None
        Lower bound (inclusive) or strict lower bound checked by the FMU.
    """

    name: str
    causality: str
    variability: str
    unit: str
    description: str
    value_reference: int
    start: float | None = None
    state: bool = False
    derivative_of: str | None = None
    min: float | None = None
    min_exclusive: float | None = None


@lru_cache(maxsize=1)
def _load() -> dict:
    text = resources.files("scara_cosim").joinpath(_SOURCE).read_text(encoding="utf-8")
    return tomllib.loads(text)


def model_info() -> dict:
    """Return the ``[model]`` table (name, description, version) of the source file."""
    return dict(_load()["model"])


@lru_cache(maxsize=1)
def plant_variables() -> tuple[Variable, ...]:
    """Return every FMU variable, in value-reference order."""
    out = []
    for vr, entry in enumerate(_load()["variable"]):
        fields = dict(entry)
        out.append(Variable(value_reference=vr, **fields))
    return tuple(out)


def _names(causality: str | None = None, state: bool | None = None) -> tuple[str, ...]:
    return tuple(v.name for v in plant_variables()
                 if causality in (None, v.causality) and state in (None, v.state))


#: The plant's inputs (the torques), in value-reference order: the FMU's, the master's,
#: the signal log's, all read from plant_variables.toml.
INPUT_NAMES = _names(causality="input")
#: The plant's outputs in value-reference order; the first four are the continuous states,
#: the ``y`` a controller is given.
OUTPUT_NAMES = _names(causality="output")
#: The continuous states (``q1 q2 qd1 qd2``), of which model exchange gives derivatives.
STATE_NAMES = _names(state=True)


def _parameter_variables() -> tuple[Variable, ...]:
    return tuple(v for v in plant_variables() if v.causality == "parameter")


class ParameterError(ValueError):
    """A value the FMU would refuse for one of its parameters; the message names it."""


def parameter_variables() -> dict[str, Variable]:
    """FMU parameters by name (``causality == "parameter"``), in value-reference order."""
    return {v.name: v for v in _parameter_variables()}


def check_parameter(name: str, value: float) -> float:
    """An absolute value for FMU parameter ``name``, checked as the FMU would check it.

    Raises
    ------
    ParameterError
        For a name that is not an FMU parameter (the message lists the accepted ones), a
        non-finite value, or one below the parameter's bound.
    """
    params = parameter_variables()
    if name not in params:
        raise ParameterError(f"unknown FMU parameter {name!r}; accepted: {', '.join(params)}")
    value = float(value)
    var = params[name]
    if not math.isfinite(value):
        raise ParameterError(f"{name}={value!r} is not finite")
    if var.min is not None and value < var.min:
        raise ParameterError(f"{name}={value:g} is below its minimum {var.min:g}")
    if var.min_exclusive is not None and value <= var.min_exclusive:
        raise ParameterError(f"{name}={value:g}: it must stay above {var.min_exclusive:g}")
    return value


def _as_start_values(self) -> dict[str, float]:
    """Return the parameters as an FMU ``start_values`` mapping."""
    return dataclasses.asdict(self)


def _parameters_class() -> type:
    """A frozen dataclass with one float field per FMU parameter of the source file.

    The field names, their order and the docstring come from ``plant_variables.toml``,
    so a parameter added there is a field here without a second list to keep in step.
    """
    variables = _parameter_variables()
    lines = [f"{v.name} : float\n    {v.description}"
             + ("." if v.unit == "1" else f", in {v.unit}.") for v in variables]
    doc = ("Coefficients of the SR-800 model (docs/model.md), one field per FMU parameter.\n\n"
           "The fields are the parameters of ``plant_variables.toml``, in its order. Use\n"
           ":func:`nominal_parameters` to get the defaults; ``dataclasses.replace`` to vary "
           "one.\n\nAttributes\n----------\n" + "\n".join(lines) + "\n")
    cls = dataclasses.make_dataclass(
        "PlantParameters", [(v.name, float) for v in variables], frozen=True,
        namespace={"__doc__": doc, "as_start_values": _as_start_values})
    cls.__module__ = __name__  # pickled by reference, e.g. into worker processes
    return cls


if TYPE_CHECKING:
    class PlantParameters:
        """What type checkers see of the class made from the TOML file: float fields."""

        def __init__(self, **fields: float) -> None: ...
        def __getattr__(self, name: str) -> float: ...
        def as_start_values(self) -> dict[str, float]: ...
else:
    PlantParameters = _parameters_class()


@lru_cache(maxsize=1)
def nominal_parameters() -> PlantParameters:
    """Return the nominal plant parameters (FP = 1) from ``plant_variables.toml``.

    See Also
    --------
    dataclasses.replace : a modified copy, e.g. another FP.
    plant_variables : every variable of the FMU, parameters among them.

    Examples
    --------
    >>> from scara_cosim.model import nominal_parameters
    >>> p = nominal_parameters()
    >>> p.FP, p.l1, p.l2
    (1.0, 0.445, 0.355)
    >>> import dataclasses
    >>> dataclasses.replace(p, FP=20.0).FP
    20.0
    """
    missing = [v.name for v in _parameter_variables() if v.start is None]
    if missing:
        raise KeyError(f"{_SOURCE} gives no start value for parameters {missing}")
    return PlantParameters(**{v.name: float(v.start) for v in _parameter_variables()})
