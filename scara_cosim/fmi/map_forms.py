"""A controller FMU's variable map from any form a user gives it: text, a table, an SSP file, or the map itself."""

from __future__ import annotations

from collections.abc import Mapping

from .ssp_map import read_ssp_map
from .variable_map import GRAMMAR, VariableMap, VariableMapError, map_from_table, parse_map

__all__ = ["MAP_FILE_SUFFIXES", "as_variable_map"]

#: The files a map may be read from: an SSP system structure or an SSP archive.
MAP_FILE_SUFFIXES = (".ssd", ".ssp")


def as_variable_map(value: object, where: str = "map") -> VariableMap | None:
    """The map ``value`` says: None or empty (no map), a :class:`VariableMap`, the text
    of :func:`parse_map`, the path of an .ssd or .ssp file (its connections:
    :func:`scara_cosim.fmi.ssp_map.read_ssp_map`), or a mapping of entries."""
    if value is None or isinstance(value, VariableMap):
        return value or None
    if isinstance(value, Mapping):
        return map_from_table(value, where) if value else None
    if not isinstance(value, str):
        text = str(value)
        if not text.lower().endswith(MAP_FILE_SUFFIXES):
            raise VariableMapError(f"{where} = {value!r} is not a map: give entries "
                                   f"{GRAMMAR}, or an .ssd or .ssp file")
        return read_ssp_map(text)
    if value.strip().lower().endswith(MAP_FILE_SUFFIXES) and "=" not in value:
        return read_ssp_map(value.strip())
    return parse_map(value, where)
