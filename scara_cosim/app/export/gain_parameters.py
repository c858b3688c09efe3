"""An exported controller's gains as FMU parameters: kp=(a, b) as kp1 and kp2, a scalar gain as one, and back."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping

from scara_cosim.model.controller_interface import CONTROLLER_INPUT_NAMES, CONTROLLER_OUTPUT_NAMES
from scara_cosim.study import ControllerSpec

__all__ = ["GainParameter", "gain_parameters", "gain_changes"]


@dataclasses.dataclass(frozen=True)
class GainParameter:
    """One tunable parameter of an exported controller FMU.

    Attributes
    ----------
    name : str
        The FMU's variable: ``kp1`` (joint 1 of ``kp``) or ``singular_det`` (a scalar).
    gain : str
        The law's gain (its constructor argument).
    joint : int or None
        0 or 1 for a gain per joint, None for a scalar one.
    start : float
        The value the exported spec gives it.
    """

    name: str
    gain: str
    joint: int | None
    start: float

    def as_config(self) -> dict:
        """Its entry in the FMU's ``controller.json``."""
        return dataclasses.asdict(self)


def _number(value) -> float | None:
    if isinstance(value, bool):
        return None
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None


def _pair(value) -> tuple[float, float] | None:
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        return None
    a, b = _number(value[0]), _number(value[1])
    return None if a is None or b is None else (a, b)


def _keeps_two(spec: ControllerSpec, gain: str, pair: tuple[float, float]) -> bool:
    """Whether the law keeps two different values of ``gain`` (a gain per joint): it holds
    two already, or it holds a pair it is given. TaskSpaceSlidingMode reports its scalar
    singular_det as a pair of equal values and keeps only the first of a pair."""
    if pair[0] != pair[1]:
        return True
    probe = (pair[0], pair[0] * 2.0 if pair[0] else 1.0)
    try:
        kept = spec.with_gains(**{gain: probe}).build().gains().get(gain)
    except (TypeError, ValueError):  # the law refuses the probe: one value is all it takes
        return False
    return _pair(kept) == probe


def gain_parameters(spec: ControllerSpec) -> tuple[GainParameter, ...]:
    """The FMU parameters of ``spec``'s gains, in the order of its law's ``gains()``.

    A gain the law keeps per joint (``kp=(a, b)``) is two parameters, ``kp1`` and ``kp2``;
    a scalar gain is one under its own name; a gain that is not a number (or a pair of
    numbers) is not exported.

    Raises
    ------
    ValueError
        When a parameter's name is also an input or output of the controller interface,
        or the name of another parameter (the message names it).
    """
    found: list[GainParameter] = []
    for gain, value in spec.build().gains().items():
        pair = _pair(value)
        if pair is not None and _keeps_two(spec, gain, pair):
            found += [GainParameter(f"{gain}{j + 1}", gain, j, pair[j]) for j in (0, 1)]
            continue
        number = pair[0] if pair is not None else _number(value)
        if number is not None:
            found.append(GainParameter(gain, gain, None, number))
    taken = set(CONTROLLER_INPUT_NAMES) | set(CONTROLLER_OUTPUT_NAMES)
    for parameter in found:
        if parameter.name in taken:
            raise ValueError(f"controller {spec.key!r}: its gain {parameter.gain!r} would be "
                             f"the FMU parameter {parameter.name!r}, a name the FMU already "
                             "has (an interface variable or another gain's parameter)")
        taken.add(parameter.name)
    return tuple(found)


def gain_changes(parameters: Iterable[GainParameter],
                 values: Mapping[str, float]) -> dict[str, float | tuple[float, float]]:
    """The law's gains to change for the parameter ``values`` (by parameter name): each gain
    any of whose parameters differs from its start, a pair for a gain per joint."""
    by_gain: dict[str, list[GainParameter]] = {}
    for parameter in parameters:
        by_gain.setdefault(parameter.gain, []).append(parameter)
    changes: dict[str, float | tuple[float, float]] = {}
    for gain, listed in by_gain.items():
        if all(values.get(p.name, p.start) == p.start for p in listed):
            continue
        if listed[0].joint is None:
            changes[gain] = float(values[listed[0].name])
        else:
            joints = sorted(listed, key=lambda p: p.joint)
            changes[gain] = tuple(float(values.get(p.name, p.start)) for p in joints)
    return changes
