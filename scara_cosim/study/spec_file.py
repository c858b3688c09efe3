"""One way to read and check a TOML spec file, shared by the sweep and the tuning specs.

Each refusal is one line that names the key (as ``table.key`` or ``[table]``) and the
value, raised as the spec's own error class before anything runs; the commands print it
and exit 2. A spec's parser keeps only what is its own: which keys, which bounds, and the
checks that relate one key to another.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Collection, Mapping
from pathlib import Path
from typing import NoReturn

from scara_cosim.control import is_fmu_path
from scara_cosim.fmi.map_forms import as_variable_map
from scara_cosim.fmi.variable_map import VariableMap, VariableMapError

__all__ = ["SpecFileError", "SpecChecks"]


class SpecFileError(ValueError):
    """A spec file that cannot run; the message names the offending key or value."""


@dataclasses.dataclass(frozen=True)
class SpecChecks:
    """The checks of one kind of spec, each raising ``error`` (a :class:`SpecFileError`)."""

    error: type[SpecFileError] = SpecFileError

    def fail(self, message: str) -> NoReturn:
        """Refuse the spec with ``message``."""
        raise self.error(message)

    def read(self, path: str | Path) -> str:
        """The text of the spec file ``path``."""
        try:
            return Path(path).read_text(encoding="utf-8")
        except OSError as exc:
            self.fail(f"cannot read the spec {str(path)!r}: {exc.strerror or exc}")

    def parse(self, text: str, source: str) -> dict:
        """The TOML document ``text`` (read from ``source``) as a dict."""
        try:
            return tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            self.fail(f"{source} is not valid TOML: {exc}")

    def unknown(self, table: Mapping, accepted: Collection[str], where: str) -> None:
        """Refuse a key of ``table`` that is not ``accepted`` (``where``: "[noise]")."""
        for key in table:
            if key not in accepted:
                self.fail(f"unknown key {key!r} in {where}; accepted: "
                          f"{', '.join(sorted(accepted))}")

    def required(self, table: Mapping, keys: Collection[str], where: str,
                 note: str = "") -> None:
        """Refuse ``table`` (``where``) when one of ``keys`` is missing."""
        for key in keys:
            if key not in table:
                self.fail(f"{where} needs {key}{note}")

    def table(self, data: Mapping, key: str, accepted: Collection[str] | None = None,
              within: str = "") -> dict:
        """``data[key]`` (``{}`` when absent), a table; ``within`` is its parent's dotted
        name and a dot ("constraints."), and ``accepted`` its keys when they are known."""
        name = f"{within}{key}"
        value = data.get(key, {})
        if not isinstance(value, dict):
            self.fail(f"{name} must be a table ([{name}]), not {value!r}")
        if accepted is not None:
            self.unknown(value, accepted, f"[{name}]")
        return value

    def number(self, value, where: str, *, low: float | None = None, low_open: bool = False,
               high: float | None = None) -> float:
        """A finite number, at least (``low_open``: above) ``low`` and below ``high``."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(f"{where} = {value!r} is not a number")
        value = float(value)
        if not math.isfinite(value):
            self.fail(f"{where} = {value!r} is not finite")
        if low is not None and (value <= low if low_open else value < low):
            self.fail(f"{where} = {value!r} must be {'>' if low_open else '>='} {low:g}")
        if high is not None and not value < high:
            self.fail(f"{where} = {value!r} must be < {high:g}")
        return value

    def integer(self, value, where: str, low: int) -> int:
        """An integer (a TOML integer, no float or bool) of at least ``low``."""
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(f"{where} = {value!r} is not an integer (it must be >= {low})")
        if value < low:
            self.fail(f"{where} = {value!r} must be an integer >= {low}")
        return value

    def boolean(self, value, where: str) -> bool:
        """A TOML boolean."""
        if not isinstance(value, bool):
            self.fail(f"{where} = {value!r} must be true or false")
        return value

    def variable_maps(self, data: Mapping, controllers: Collection[str]
                      ) -> dict[str, VariableMap]:
        """``[map."ctrl.fmu"]``: each controller FMU's variable map, a table of entries
        (``theta1 = "57.29577951308232*q1"``) or a string (``--map``'s text, or an .ssd
        or .ssp file); checked against the FMU where its spec is made."""
        table = self.table(data, "map")
        fmus = [k for k in controllers if is_fmu_path(k)]
        out = {}
        for key, value in table.items():
            where = f'map."{key}"'
            if key not in fmus:
                self.fail(f"[{where}]: {key!r} is not a controller FMU of this spec's "
                          f"controllers; they are {fmus}")
            if not isinstance(value, (dict, str)):
                self.fail(f"{where} = {value!r} must be a table of entries or a string")
            try:
                out[key] = as_variable_map(value, where)
            except VariableMapError as exc:
                self.fail(str(exc))
        return out

    def one_of(self, value, where: str, choices: Collection[str]) -> str:
        """One of ``choices``, in their order in the message."""
        if value not in choices:
            self.fail(f"{where} = {value!r} is not one of {', '.join(choices)}")
        return value
