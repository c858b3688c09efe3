"""A controller FMU's variable map read from an SSP 1.0 system: the connections between plant, reference and controller.

In a system structure (``SystemStructure.ssd``, alone or in an ``.ssp`` archive) the
plant is the element whose connectors ``tau1`` and ``tau2`` are the end of a connection,
and the controller the element those two connections start at. Every connection that
ends at the controller gives an input entry (the controller's connector = the plant's
output, or the reference's column of that name), the two torque connections the output
entries; an ``ssc:LinearTransformation`` (``end = factor * start + offset``, SSP 1.0)
is the entry's factor and offset. Other connections are the system's own business.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from scara_cosim.model.controller_interface import (CONTROLLER_OUTPUT_NAMES, MEASURED_NAMES,
                                                    REFERENCE_NAMES)

from .variable_map import Conversion, VariableMap, VariableMapError

__all__ = ["SSD_NAMESPACE", "SSC_NAMESPACE", "SSD_FILE", "read_ssp_map", "ssd_map",
           "extract_ssp_controller"]

#: SSP 1.0's namespaces of the system structure and of its common elements.
SSD_NAMESPACE = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NAMESPACE = "http://ssp-standard.org/SSP1/SystemStructureCommon"
#: The system structure's name inside an SSP archive (SSP 1.0, 3.1).
SSD_FILE = "SystemStructure.ssd"
_OTHER_TRANSFORMATIONS = ("BooleanMappingTransformation", "IntegerMappingTransformation",
                          "EnumerationMappingTransformation")


def _ssd(name: str) -> str:
    return f"{{{SSD_NAMESPACE}}}{name}"


def _ssc(name: str) -> str:
    return f"{{{SSC_NAMESPACE}}}{name}"


def read_ssp_map(path: str | Path) -> VariableMap:
    """The map of the file ``path``: an ``.ssd``, or an ``.ssp`` archive's system structure.

    Raises
    ------
    VariableMapError
        For a file that cannot be read or parsed, or a system that does not wire one
        controller to the plant's tau1 and tau2 (the message says which connection).
    """
    where = str(path)
    try:
        if where.lower().endswith(".ssp"):
            with zipfile.ZipFile(path) as archive:
                text = archive.read(SSD_FILE)
        else:
            text = Path(path).read_bytes()
        root = ET.fromstring(text)
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError) as exc:
        raise VariableMapError(f"the SSP system {where!r} cannot be read: "
                               f"{getattr(exc, 'strerror', None) or exc}") from None
    return ssd_map(root, where)


def _connections(root: ET.Element, where: str) -> list[ET.Element]:
    system = root.find(_ssd("System"))
    if root.tag != _ssd("SystemStructureDescription") or system is None:
        raise VariableMapError(f"{where} is no SSP 1.0 system structure (root "
                               f"ssd:SystemStructureDescription with an ssd:System)")
    return system.findall(f"{_ssd('Connections')}/{_ssd('Connection')}")


def _units(root: ET.Element) -> dict[tuple[str, str], str]:
    """(element, connector) to the unit its ssc:Real declares, where it declares one."""
    found = {}
    for element in root.iter():
        if element.tag not in (_ssd("Component"), _ssd("System")):
            continue
        for connector in element.findall(f"{_ssd('Connectors')}/{_ssd('Connector')}"):
            real = connector.find(_ssc("Real"))
            if real is not None and real.get("unit"):
                found[(element.get("name", ""), connector.get("name", ""))] = real.get("unit")
    return found


def _conversion(c: ET.Element, target: str, source: str, units, where: str) -> Conversion:
    text = (f"{c.get('startElement', '')}.{c.get('startConnector')} -> "
            f"{c.get('endElement', '')}.{c.get('endConnector')}")
    for other in _OTHER_TRANSFORMATIONS:
        if c.find(_ssc(other)) is not None:
            raise VariableMapError(f"{where}: connection {text} has an ssc:{other}; a real "
                                   "signal takes an ssc:LinearTransformation only")
    linear = c.find(_ssc("LinearTransformation"))
    start = units.get((c.get("startElement", ""), c.get("startConnector", "")))
    end = units.get((c.get("endElement", ""), c.get("endConnector", "")))
    if (start and end and start != end and linear is None
            and c.get("suppressUnitConversion", "false") != "true"):
        raise VariableMapError(
            f"{where}: connection {text} joins units {start} and {end}; the unit conversion "
            "SSP implies is not applied here: give it as an ssc:LinearTransformation (or set "
            "suppressUnitConversion=\"true\")")
    values = []
    for attribute, default in (("factor", "1"), ("offset", "0")):
        raw = default if linear is None else linear.get(attribute, default)
        try:
            value = float(raw)
        except ValueError:
            value = math.nan
        if not math.isfinite(value) or (attribute == "factor" and value == 0.0):
            raise VariableMapError(f"{where}: connection {text}: {attribute}={raw!r} must be "
                                   f"finite{' and not zero' if attribute == 'factor' else ''}")
        values.append(value)
    return Conversion(target, source, values[0], values[1])


def _wired(connections: list[ET.Element], where: str) -> tuple[str, str, dict]:
    """(plant, controller, torques): the two elements the torque connections join, and
    the connection into each of tau1, tau2."""
    torques = {}
    for c in connections:
        if c.get("endConnector") in CONTROLLER_OUTPUT_NAMES and c.get("endElement"):
            torques.setdefault(c.get("endConnector"), []).append(c)
    for name in CONTROLLER_OUTPUT_NAMES:
        if len(torques.get(name, [])) != 1:
            raise VariableMapError(
                f"{where}: {len(torques.get(name, []))} connections end at a connector "
                f"{name!r}; the plant's {name} must be the end of exactly one")
    ends = [(torques[n][0].get("endElement"), torques[n][0].get("startElement"))
            for n in CONTROLLER_OUTPUT_NAMES]
    if len(set(ends)) != 1 or not ends[0][1]:
        raise VariableMapError(f"{where}: tau1 and tau2 must come from one controller element "
                               f"into one plant element; the connections give {ends}")
    plant, controller = ends[0]
    return plant, controller, torques


def ssd_map(root: ET.Element, where: str = "ssd") -> VariableMap:
    """The map of a parsed system structure ``root`` (see the module's description)."""
    connections = _connections(root, where)
    plant, controller, torques = _wired(connections, where)
    units = _units(root)
    entries = []
    for c in connections:
        if c.get("endElement") != controller:
            continue
        source = c.get("startConnector")
        names = MEASURED_NAMES if c.get("startElement") == plant else REFERENCE_NAMES
        if source not in names:  # the plant gives its outputs, the rest the reference
            raise VariableMapError(
                f"{where}: connection {c.get('startElement')}.{source} -> {controller}."
                f"{c.get('endConnector')}: {source!r} is not one of the "
                f"{'plant outputs' if names is MEASURED_NAMES else 'reference columns'} "
                f"{list(names)}")
        entries.append(_conversion(c, c.get("endConnector"), source, units, where))
    entries += [_conversion(torques[n][0], n, torques[n][0].get("startConnector"), units, where)
                for n in CONTROLLER_OUTPUT_NAMES]
    return VariableMap(tuple(entries), where)


def extract_ssp_controller(path: str | Path, folder: str | Path) -> Path:
    """The controller FMU of the ``.ssp`` archive ``path``, written into ``folder``: the
    element the torque connections start at, its ``source`` a file of the archive (as
    ``scara-cosim export ssp`` and other tools pack it, ``resources/NAME.fmu``).

    Raises
    ------
    VariableMapError
        For an archive that cannot be read, a system that does not wire one controller to
        the plant, or a controller whose source is not an FMU inside the archive.
    """
    where = str(path)
    try:
        with zipfile.ZipFile(path) as archive:
            root = ET.fromstring(archive.read(SSD_FILE))
            _, controller, _ = _wired(_connections(root, where), where)
            element = next((e for e in root.iter(_ssd("Component"))
                            if e.get("name") == controller), None)
            source = "" if element is None else (element.get("source") or "")
            member = source.removeprefix("./")
            if not member.lower().endswith(".fmu") or member not in archive.namelist():
                raise VariableMapError(
                    f"{where}: the controller element {controller!r} has the source "
                    f"{source!r}, which is not an FMU inside the archive")
            target = Path(folder) / Path(member).name
            target.write_bytes(archive.read(member))
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError) as exc:
        raise VariableMapError(f"the SSP system {where!r} cannot be read: "
                               f"{getattr(exc, 'strerror', None) or exc}") from None
    return target
