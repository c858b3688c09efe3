"""The map between a controller FMU's own variable names and the controller interface's: its grammar, parsing and checks.

An entry says where a value goes and what it is made of, in the direction the value
flows (docs/controller-fmus.md#names-and-units):

    FMU_INPUT = [FACTOR*]INTERFACE_INPUT[+OFFSET]     theta1=57.29577951308232*q1
    TORQUE    = [FACTOR*]FMU_OUTPUT[+OFFSET]          tau1=-1*Out1, tau2=-Out2

that is ``target = factor * source + offset``, as an SSP connection's
``LinearTransformation`` says it (SSP 1.0, 5.3.2.1). The factor may also follow the
name (``q1*57.3``), ``-name`` is a factor of -1, and the offset is ``+c`` or ``-c``.
Entries are separated by commas. The pure part lives here; checking a map against one
FMU's variables (:func:`wire`) needs only their names.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping, Sequence

from scara_cosim.model.controller_interface import CONTROLLER_INPUT_NAMES, CONTROLLER_OUTPUT_NAMES

__all__ = ["VariableMapError", "Conversion", "VariableMap", "Wiring", "parse_map",
           "map_from_table", "wire", "GRAMMAR"]

#: An entry's form, as the messages say it.
GRAMMAR = "FMU_INPUT=[FACTOR*]INTERFACE_INPUT[+OFFSET] or TORQUE=[FACTOR*]FMU_OUTPUT[+OFFSET]"
_NUMBER = r"(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|inf(?:inity)?|nan)"
_NAME = r"[A-Za-z_][\w.\[\]$]*"
_EXPRESSION = re.compile(
    rf"(?P<sign>[+-])?(?:(?P<lead>{_NUMBER})\*)?(?P<name>{_NAME})"
    rf"(?:\*(?P<trail>{_NUMBER}))?(?:(?P<osign>[+-])(?P<offset>{_NUMBER}))?", re.IGNORECASE)


class VariableMapError(ValueError):
    """A variable map that cannot be read or does not fit the FMU; the message names the
    entry and the names it could have used."""


@dataclasses.dataclass(frozen=True)
class Conversion:
    """One entry of a map: ``target = factor * source + offset``.

    Attributes
    ----------
    target, source : str
        For an input, the FMU's input and the interface's; for a torque, the torque
        (tau1, tau2) and the FMU's output.
    factor : float
        Finite and non-zero.
    offset : float
        Finite; added only when it is not 0, so that a rename or a sign is exact.
    """

    target: str
    source: str
    factor: float = 1.0
    offset: float = 0.0

    def apply(self, value: float) -> float:
        """The target's value for the source's ``value`` (the loops do the same operations)."""
        out = value * self.factor
        return out + self.offset if self.offset != 0.0 else out

    @property
    def text(self) -> str:
        """The entry as the grammar writes it (numbers as ``repr``, which reads back)."""
        body = self.source if self.factor == 1.0 else f"{self.factor!r}*{self.source}"
        if self.offset != 0.0:
            body += f"{'+' if self.offset > 0 else '-'}{abs(self.offset)!r}"
        return f"{self.target}={body}"


@dataclasses.dataclass(frozen=True)
class VariableMap:
    """A controller FMU's variable map: its entries, in the order given.

    Attributes
    ----------
    entries : tuple of Conversion
    origin : str
        Where it was read (``--map``, ``[map."ctrl.fmu"]``, an .ssd file), for messages;
        not compared.
    """

    entries: tuple[Conversion, ...] = ()
    origin: str = dataclasses.field(default="", compare=False)

    @property
    def text(self) -> str:
        """The map as ``--map`` takes it."""
        return ",".join(e.text for e in self.entries)

    def __bool__(self) -> bool:
        return bool(self.entries)


@dataclasses.dataclass(frozen=True)
class Wiring:
    """A map resolved against one FMU: what each of its inputs gets, where each torque
    comes from.

    Attributes
    ----------
    inputs : tuple of Conversion
        One per FMU input, in the model description's order: target the FMU's input,
        source the interface input.
    torques : tuple of 2 Conversion
        tau1 and tau2: source the FMU's output.
    """

    inputs: tuple[Conversion, ...]
    torques: tuple[Conversion, Conversion]

    @property
    def identity(self) -> bool:
        """Every value passes unchanged under its own name (no map, or one that renames
        nothing)."""
        return all(c.target == c.source and c.factor == 1.0 and c.offset == 0.0
                   for c in (*self.inputs, *self.torques))

    @property
    def output_names(self) -> tuple[str, str]:
        """The FMU's outputs read as tau1 and tau2."""
        return self.torques[0].source, self.torques[1].source


def _number(text: str, entry: str, what: str) -> float:
    value = float(text)
    if not math.isfinite(value) or (what == "factor" and value == 0.0):
        need = "finite and not zero" if what == "factor" else "finite"
        raise VariableMapError(f"map entry {entry!r}: the {what} {text} must be {need}")
    return value


def _entry(text: str, where: str) -> Conversion:
    target, eq, expression = (part.strip() for part in text.partition("="))
    expression = "".join(expression.split())
    found = _EXPRESSION.fullmatch(expression)
    if not (eq and target and found) or "=" in expression:
        raise VariableMapError(f"{where}: entry {text.strip()!r} must look like {GRAMMAR}, "
                               "e.g. theta1=57.29577951308232*q1 or tau1=-1*Out1")
    if found["lead"] and found["trail"]:
        raise VariableMapError(f"{where}: entry {text.strip()!r} has two factors; give one")
    factor = _number(found["lead"] or found["trail"] or "1", text.strip(), "factor")
    factor = -factor if found["sign"] == "-" else factor
    offset = 0.0
    if found["offset"]:
        offset = _number(found["offset"], text.strip(), "offset")
        offset = -offset if found["osign"] == "-" else offset
    return Conversion(target, found["name"], factor, offset)


def parse_map(text: str, where: str = "--map") -> VariableMap:
    """A map written as ``--map`` takes it: entries separated by commas.

    Raises
    ------
    VariableMapError
        For an entry outside the grammar, or a factor or offset that is not finite (or a
        factor of 0); the message names the entry.

    Examples
    --------
    >>> parse_map("theta1=57.29577951308232*q1, tau1=-Out1").text
    'theta1=57.29577951308232*q1,tau1=-1.0*Out1'
    """
    parts = [p for p in text.split(",") if p.strip()]
    if not parts:
        raise VariableMapError(f"{where} {text!r} has no entry; it must look like {GRAMMAR}")
    return VariableMap(tuple(_entry(p, where) for p in parts), where)


def map_from_table(table: Mapping, where: str) -> VariableMap:
    """A map given as a TOML table (``[map."ctrl.fmu"]``: ``theta1 = "57.3*q1"``)."""
    if not isinstance(table, Mapping) or not table:
        raise VariableMapError(f"{where} must be a non-empty table of entries "
                               f"NAME = \"EXPRESSION\", not {table!r}")
    entries = []
    for target, expression in table.items():
        if not isinstance(expression, str):
            raise VariableMapError(f"{where}.{target} = {expression!r} must be a string "
                                   "such as \"57.29577951308232*q1\"")
        entries.append(_entry(f"{target}={expression}", where))
    return VariableMap(tuple(entries), where)


def _reversed_hint(entry: Conversion, fmu_inputs, fmu_outputs) -> str:
    if entry.target in fmu_outputs and entry.source in CONTROLLER_OUTPUT_NAMES:
        return (f"{entry.target} is an output of the FMU and {entry.source} the torque it "
                f"gives: the left side is where the value goes, write "
                f"'{entry.source}={entry.target}'")
    if entry.target in CONTROLLER_INPUT_NAMES and entry.source in fmu_inputs:
        return (f"{entry.source} is the FMU's input: the left side is where the value "
                f"goes, write '{entry.source}={entry.target}'")
    return (f"{entry.target!r} is neither an input of the FMU (its inputs are "
            f"{list(fmu_inputs)}) nor a torque {list(CONTROLLER_OUTPUT_NAMES)}")


def _check_entries(entries: Sequence[Conversion], fmu_inputs, fmu_outputs) -> None:
    seen: dict[str, Conversion] = {}
    read: dict[str, Conversion] = {}
    for e in entries:
        if e.target in seen:
            raise VariableMapError(f"the map names {e.target} twice: {seen[e.target].text!r} "
                                   f"and {e.text!r}")
        seen[e.target] = e
        if e.target in CONTROLLER_OUTPUT_NAMES:
            if e.source not in fmu_outputs:
                raise VariableMapError(f"map entry {e.text!r}: {e.source!r} is not an output "
                                       f"of the FMU; its outputs are {list(fmu_outputs)}")
        elif e.target in fmu_inputs:
            if e.source not in CONTROLLER_INPUT_NAMES:
                raise VariableMapError(
                    f"map entry {e.text!r}: {e.source!r} is not one of the interface's "
                    f"inputs {list(CONTROLLER_INPUT_NAMES)}")
        else:
            raise VariableMapError(f"map entry {e.text!r}: "
                                   + _reversed_hint(e, fmu_inputs, fmu_outputs))
        if e.source in read:  # most often a typo: theta2=q1 meant q2
            raise VariableMapError(f"map entries {read[e.source].text!r} and {e.text!r} both "
                                   f"read {e.source}; each value feeds one variable")
        read[e.source] = e


def wire(variable_map: VariableMap | None, fmu_inputs: Sequence[str],
         fmu_outputs: Sequence[str]) -> Wiring:
    """Resolve ``variable_map`` against an FMU's input and output names.

    An FMU input the map does not name must be an interface input (it gets that value
    unchanged); a torque the map does not name is read from the FMU's output of its name.

    Raises
    ------
    VariableMapError
        For a name that is not the FMU's (or not the interface's), an entry written the
        wrong way round, a variable mapped twice, two entries that read one value, an
        unmapped FMU input that is not an interface input, or a torque with no source.
    """
    entries = () if variable_map is None else variable_map.entries
    _check_entries(entries, fmu_inputs, fmu_outputs)
    given = {e.target: e for e in entries}
    inputs = []
    for name in fmu_inputs:
        if name not in given and name not in CONTROLLER_INPUT_NAMES:
            raise VariableMapError(
                f"input {name!r} is not one of the interface's inputs "
                f"{list(CONTROLLER_INPUT_NAMES)}; no map entry names it (--map {name}=q1, "
                f"say)")
        inputs.append(given.get(name, Conversion(name, name)))
    torques = []
    for name in CONTROLLER_OUTPUT_NAMES:
        if name not in given and name not in fmu_outputs:
            raise VariableMapError(
                f"it has no output {name!r}; a controller FMU must declare the outputs "
                f"{list(CONTROLLER_OUTPUT_NAMES)}, or a map entry names the output each "
                f"comes from (its outputs are {list(fmu_outputs)}: --map {name}=NAME)")
        torques.append(given.get(name, Conversion(name, name)))
    return Wiring(tuple(inputs), (torques[0], torques[1]))
