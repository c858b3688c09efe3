"""A controller FMU's parameters by type (real, integer, Boolean, enumeration): the values each takes and the FMI call that sets it."""

from __future__ import annotations

import dataclasses
import math

__all__ = ["ParameterType", "parameter_type", "start_value", "PARAMETER_TYPES"]

# The model description's type of each kind of parameter, FMI 2.0 and 3.0 together.
_REAL = ("Real", "Float64")
_BOOLEAN = ("Boolean",)
_ENUMERATION = ("Enumeration",)
# An integer type's own range: FMI 2.0's Integer is an int32 (fmi2Integer), FMI 3.0 names
# its widths.
_INTEGER_RANGES = {"Integer": (-2**31, 2**31 - 1),
                   **{f"Int{b}": (-2**(b - 1), 2**(b - 1) - 1) for b in (8, 16, 32, 64)},
                   **{f"UInt{b}": (0, 2**b - 1) for b in (8, 16, 32, 64)}}
#: Every type a controller FMU's parameter may have (a gain, a mode switch).
PARAMETER_TYPES = (*_REAL, *_INTEGER_RANGES, *_BOOLEAN, *_ENUMERATION)
# fmpy's method that sets a parameter of each type: an FMI 2.0 enumeration is set with
# fmi2SetInteger, an FMI 3.0 one with fmi3SetInt64 (FMI 3.0, 2.4.7.4).
_SETTERS = {2: {"Real": "setReal", "Integer": "setInteger", "Boolean": "setBoolean",
                "Enumeration": "setInteger"},
            3: {"Float64": "setFloat64", "Boolean": "setBoolean", "Enumeration": "setInt64",
                **{name: f"set{name}" for name in _INTEGER_RANGES if name != "Integer"}}}
_TRUE, _FALSE = ("true", "1"), ("false", "0")


@dataclasses.dataclass(frozen=True)
class ParameterType:
    """What one parameter of a controller FMU takes, read from its model description.

    Attributes
    ----------
    type : str
        The model description's type: ``Real`` or ``Float64``, an integer type
        (``Integer``, ``Int8`` ... ``UInt64``), ``Boolean`` or ``Enumeration``.
    low, high : int or None
        An integer's or enumeration's bounds (its ``min``, ``max`` or its type's range).
    items : tuple of (name, value) pairs
        An enumeration's items.
    """

    type: str
    low: int | None = None
    high: int | None = None
    items: tuple[tuple[str, int], ...] = ()

    @property
    def kind(self) -> str:
        """``"real"``, ``"integer"``, ``"boolean"`` or ``"enumeration"``."""
        if self.type in _REAL:
            return "real"
        if self.type in _BOOLEAN:
            return "boolean"
        return "enumeration" if self.type in _ENUMERATION else "integer"

    def takes(self) -> str:
        """What it takes, as error messages say it."""
        if self.kind == "real":
            return "a finite number"
        if self.kind == "boolean":
            return "true, false, 1 or 0"
        if self.kind == "enumeration":
            listed = ", ".join(f"{n} ({v})" for n, v in self.items)
            return f"one of its items {listed}, by name or value"
        return f"an integer from {self.low} to {self.high}"

    def setter(self, fmi_version: int) -> str:
        """fmpy's method that sets it in an FMU of ``fmi_version`` (``setInteger``, ...)."""
        return _SETTERS[fmi_version][self.type]

    def value(self, given: object) -> float | int | bool:
        """``given`` as the FMU's value of this type.

        Raises
        ------
        ValueError
            When ``given`` is not one it takes (:meth:`takes` says what it takes).
        """
        found = _PARSERS[self.kind](self, given)
        if found is None:
            raise ValueError(f"takes {self.takes()}")
        return found


def _real(_kind: ParameterType, given) -> float | None:
    try:
        number = float(given)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None


def _integral(given) -> int | None:
    """An integral number as an int (1 and 1.0 and "1"), else None; a bool is not one."""
    if isinstance(given, bool):
        return None
    if isinstance(given, int):
        return given
    if isinstance(given, str):
        try:
            return int(given.strip())
        except ValueError:
            return None
    try:
        number = float(given)
    except (TypeError, ValueError):
        return None
    return int(number) if math.isfinite(number) and number.is_integer() else None


def _integer(kind: ParameterType, given) -> int | None:
    number = _integral(given)
    if number is None or not kind.low <= number <= kind.high:
        return None
    return number


def _boolean(_kind: ParameterType, given) -> bool | None:
    if isinstance(given, bool):
        return given
    if isinstance(given, str):
        text = given.strip().lower()
        return True if text in _TRUE else False if text in _FALSE else None
    number = _integral(given)
    return {1: True, 0: False}.get(number) if number is not None else None


def _enumeration(kind: ParameterType, given) -> int | None:
    by_name = dict(kind.items)
    if isinstance(given, str) and given.strip() in by_name:
        return by_name[given.strip()]
    number = _integral(given)
    return number if number in by_name.values() else None


_PARSERS = {"real": _real, "integer": _integer, "boolean": _boolean,
            "enumeration": _enumeration}


def _bound(text, fallback: int) -> int:
    try:
        return int(text) if text is not None else fallback
    except ValueError:
        return fallback


def parameter_type(variable) -> ParameterType | None:
    """The :class:`ParameterType` of an fmpy model variable, or None for a type a
    controller FMU's parameter may not have (String, Binary, Float32, Clock)."""
    name = variable.type
    if name not in PARAMETER_TYPES:
        return None
    if name in _REAL or name in _BOOLEAN:
        return ParameterType(name)
    declared = variable.declaredType
    if name in _ENUMERATION:
        items = tuple((str(i.name), int(i.value)) for i in (declared.items if declared else ()))
        values = [v for _, v in items] or [0]
        return ParameterType(name, min(values), max(values), items)
    low, high = _INTEGER_RANGES[name]
    # the variable's own min and max, else its declared type's, else the type's range
    low = _bound(variable.min, _bound(getattr(declared, "min", None), low))
    high = _bound(variable.max, _bound(getattr(declared, "max", None), high))
    return ParameterType(name, low, high)


def start_value(kind: ParameterType, text) -> float | int | bool:
    """A parameter's start value as its type (fmpy keeps the text); a missing one is the
    type's zero (false, an enumeration's first item). Only its type is checked, not its
    bounds: a start is the FMU's own, and a real's may be infinite.

    Raises
    ------
    ValueError
        When ``text`` is not a value of its type at all.
    """
    if text is None:
        if kind.kind == "enumeration" and kind.items:
            return kind.items[0][1]
        return {"real": 0.0, "boolean": False}.get(kind.kind, 0)
    if kind.kind == "real":
        return float(text)
    found = _boolean(kind, text) if kind.kind == "boolean" else _integral(text)
    if found is None:
        raise ValueError(f"is not {'a Boolean' if kind.kind == 'boolean' else 'an integer'}")
    return found
