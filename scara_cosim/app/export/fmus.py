"""Export a study controller, or the flower's reference, as an FMI 2.0 co-simulation FMU made with pythonfmu.

The FMU's Python slave is a fixed module of this package (:mod:`controller_slave`,
:mod:`reference_slave`); what varies, the controller's key, law and gains, travels as
a JSON resource the slave reads when it is instantiated. pythonfmu's FMUs run Python
code in the host's process (their library does not link libpython), so they need a
host that is a Python process in which ``scara_cosim`` is importable (docs/export.md).

pythonfmu is imported only here, when an FMU is built, so that ``scara-cosim --help``
and the other commands never load it.
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Mapping
from pathlib import Path

from scara_cosim.study import ControllerSpec, study_specs

from scara_cosim.app.export.controller_slave import CONFIG_FILE
from scara_cosim.app.export.gain_parameters import gain_parameters

__all__ = ["controller_spec", "export_controller", "export_reference", "declare_feedthrough"]

_HERE = Path(__file__).parent


def controller_spec(key: str, gains: Mapping[str, object] | None = None) -> ControllerSpec:
    """The study's controller under ``key`` (a study key or an import path) with ``gains``.

    Raises
    ------
    ValueError
        For an unknown key or a gain the controller does not take (the message names it).
    """
    return study_specs([key], {key: dict(gains)} if gains else None)[0]


def export_controller(spec: ControllerSpec, out: Path) -> Path:
    """Write ``spec``'s controller as an FMU at ``out`` (a ``.fmu`` path); returns ``out``.

    Its gains are tunable parameters (:func:`~.gain_parameters.gain_parameters`: ``kp1``,
    ``kp2`` for a gain per joint, one parameter for a scalar gain), started at ``spec``'s
    values.

    Raises
    ------
    ValueError
        For ``out`` not ending in ``.fmu``, or a gain whose parameter name the FMU has
        already.
    """
    config = {"key": spec.key, "controller": spec.controller, "label": spec.label,
              "gains": [[name, list(value) if isinstance(value, tuple) else value]
                        for name, value in spec.gains],
              "parameters": [p.as_config() for p in gain_parameters(spec)]}
    # its slave saves and restores its whole state (controller_slave.py), so it says so
    return _build(_HERE / "controller_slave.py", Path(out),
                  {CONFIG_FILE: json.dumps(config, indent=2) + "\n"}, can_get_and_set_state=True)


def export_reference(out: Path) -> Path:
    """Write the flower's reference FMU (outputs REFERENCE_NAMES) at ``out``; returns ``out``."""
    return _build(_HERE / "reference_slave.py", Path(out), {})


def _build(slave: Path, out: Path, resources: Mapping[str, str],
           can_get_and_set_state: bool = False) -> Path:
    """Build the FMU of the slave module ``slave`` with ``resources`` beside it, at ``out``
    (declaring ``canGetAndSetFMUstate`` when the slave saves its whole state)."""
    from pythonfmu import FmuBuilder

    if out.suffix != ".fmu":
        raise ValueError(f"FMU file {str(out)!r} must end with .fmu")
    out.parent.mkdir(parents=True, exist_ok=True)
    saved_path = list(sys.path)
    with tempfile.TemporaryDirectory(prefix="scara-cosim-export-") as folder:
        # pythonfmu imports the slave from its folder (and leaves the folder on sys.path):
        # build from a copy, so that this package's folder never becomes a top-level path
        script = Path(folder) / slave.name
        shutil.copy2(slave, script)
        files = []
        for name, text in resources.items():
            (Path(folder) / name).write_text(text, encoding="utf-8")
            files.append(Path(folder) / name)
        try:
            FmuBuilder.build_FMU(script, dest=out, project_files=files,
                                 canGetAndSetFMUstate=can_get_and_set_state)
        finally:
            sys.path[:] = saved_path
            sys.modules.pop(slave.stem, None)  # the copy's module, whose file is gone
    declare_feedthrough(out)
    return out


def declare_feedthrough(fmu: Path) -> None:
    """Make the FMU's ModelStructure say that every output depends on every input.

    pythonfmu lists the outputs without ``dependencies`` (which FMI 2.0 reads as "depends
    on all inputs", but says nothing explicit) and no ``InitialUnknowns``, which FMI 2.0
    requires for outputs whose initial value is calculated. Both lists are written here:
    each output depends on each input (direct feedthrough, ``dependent``) in
    Initialization Mode and after it.
    """
    with zipfile.ZipFile(fmu) as archive:
        entries = [(info, archive.read(info)) for info in archive.infolist()]
    root = ET.fromstring(dict((i.filename, d) for i, d in entries)["modelDescription.xml"])
    variables = root.find("ModelVariables").findall("ScalarVariable")
    inputs = [str(i + 1) for i, v in enumerate(variables) if v.get("causality") == "input"]
    outputs = [str(i + 1) for i, v in enumerate(variables) if v.get("causality") == "output"]
    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    for tag in ("Outputs", "InitialUnknowns"):
        listing = ET.SubElement(structure, tag)
        for index in outputs:
            ET.SubElement(listing, "Unknown", index=index, dependencies=" ".join(inputs),
                          dependenciesKind=" ".join("dependent" for _ in inputs))
    ET.indent(root)
    text = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
        for info, data in entries:
            archive.writestr(info.filename, text if info.filename == "modelDescription.xml"
                             else data)
