"""Export the closed loop as an SSP 1.0 archive: the plant FMU, a controller FMU and the reference FMU, connected.

The archive holds ``SystemStructure.ssd`` and ``resources/``: the plant FMU (FMI 2.0),
the exported controller and reference FMUs (:mod:`export_fmu`) and the plant's
parameter set ``plant_parameters.ssv`` (FP and t_perturb), bound to the plant's
parameters of the same names. The default experiment gives the stop time, and the
communication step as libcosim reads it: an ``osp:FixedStepAlgorithm`` annotation of
``ssd:DefaultExperiment`` (the SSP standard itself has no step size).
"""

from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from scara_cosim.model.controller_interface import (CONTROLLER_OUTPUT_NAMES, MEASURED_NAMES,
                                                    REFERENCE_NAMES)
from scara_cosim.fmi.ssp_map import SSC_NAMESPACE, SSD_FILE, SSD_NAMESPACE
from scara_cosim.sim import DEFAULT_DT
from scara_cosim.study import ControllerSpec

from scara_cosim.app.export.fmus import export_controller, export_reference

__all__ = ["SSP_NAMESPACES", "SSD_FILE", "PARAMETER_FILE", "export_ssp", "system_structure",
           "parameter_set"]

#: The SSP 1.0 namespaces (the two the map's reader knows are its), and libcosim's
#: annotations (com.opensimulationplatform).
SSP_NAMESPACES = {
    "ssd": SSD_NAMESPACE,
    "ssc": SSC_NAMESPACE,
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssb": "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
#: The plant's parameter set inside the archive, relative to the SSD.
PARAMETER_FILE = "resources/plant_parameters.ssv"
_OSP_ANNOTATION = "com.opensimulationplatform"
_SOURCES = {"plant": "resources/ScaraSR800.fmu", "controller": "resources/controller.fmu",
            "reference": "resources/reference.fmu"}


def _tag(prefix: str, name: str) -> str:
    return f"{{{SSP_NAMESPACES[prefix]}}}{name}"


def _component(elements: ET.Element, name: str, connectors: list[tuple[str, str]]) -> ET.Element:
    """A co-simulation FMU component with Real connectors ``(name, kind)``."""
    component = ET.SubElement(elements, _tag("ssd", "Component"), name=name,
                              source=_SOURCES[name], type="application/x-fmu-sharedlibrary",
                              implementation="CoSimulation")
    listing = ET.SubElement(component, _tag("ssd", "Connectors"))
    for connector, kind in connectors:
        ET.SubElement(ET.SubElement(listing, _tag("ssd", "Connector"), name=connector,
                                    kind=kind), _tag("ssc", "Real"))
    return component


def _connect(connections: ET.Element, start: str, end: str, names) -> None:
    for name in names:
        ET.SubElement(connections, _tag("ssd", "Connection"), startElement=start,
                      startConnector=name, endElement=end, endConnector=name)


def system_structure(t_end: float, dt: float, label: str) -> ET.Element:
    """The SSD of the loop plant - controller - reference, run over [0, t_end] with step dt."""
    root = ET.Element(_tag("ssd", "SystemStructureDescription"), name="scara-cosim-loop",
                      version="1.0")
    system = ET.SubElement(root, _tag("ssd", "System"), name="loop",
                           description=f"SR-800 plant under {label}, along the flower")
    elements = ET.SubElement(system, _tag("ssd", "Elements"))
    plant = _component(elements, "plant",
                       [(n, "output") for n in MEASURED_NAMES]
                       + [(n, "input") for n in CONTROLLER_OUTPUT_NAMES]
                       + [(n, "parameter") for n in ("FP", "t_perturb")])
    bindings = ET.SubElement(plant, _tag("ssd", "ParameterBindings"))
    ET.SubElement(bindings, _tag("ssd", "ParameterBinding"), source=PARAMETER_FILE)
    _component(elements, "controller",
               [(n, "input") for n in MEASURED_NAMES + REFERENCE_NAMES]
               + [(n, "output") for n in CONTROLLER_OUTPUT_NAMES])
    _component(elements, "reference", [(n, "output") for n in REFERENCE_NAMES])
    connections = ET.SubElement(system, _tag("ssd", "Connections"))
    _connect(connections, "plant", "controller", MEASURED_NAMES)
    _connect(connections, "reference", "controller", REFERENCE_NAMES)
    _connect(connections, "controller", "plant", CONTROLLER_OUTPUT_NAMES)
    experiment = ET.SubElement(root, _tag("ssd", "DefaultExperiment"), startTime="0",
                               stopTime=repr(float(t_end)))
    annotation = ET.SubElement(ET.SubElement(experiment, _tag("ssd", "Annotations")),
                               _tag("ssc", "Annotation"), type=_OSP_ANNOTATION)
    ET.SubElement(ET.SubElement(annotation, _tag("osp", "Algorithm")),
                  _tag("osp", "FixedStepAlgorithm"), baseStepSize=repr(float(dt)))
    return root


def parameter_set(fp: float, t_perturb: float) -> ET.Element:
    """The plant's parameter set: FP and t_perturb by the plant FMU's names."""
    root = ET.Element(_tag("ssv", "ParameterSet"), version="1.0", name="plant")
    parameters = ET.SubElement(root, _tag("ssv", "Parameters"))
    for name, value in (("FP", fp), ("t_perturb", t_perturb)):
        ET.SubElement(ET.SubElement(parameters, _tag("ssv", "Parameter"), name=name),
                      _tag("ssv", "Real"), value=repr(float(value)))
    return root


def _xml(root: ET.Element) -> bytes:
    for prefix, uri in SSP_NAMESPACES.items():
        ET.register_namespace(prefix, uri)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def export_ssp(spec: ControllerSpec, out: Path, plant_fmu: Path, *, t_end: float,
               fp: float = 1.0, t_perturb: float = 0.0, dt: float = DEFAULT_DT) -> Path:
    """Write the SSP of ``spec``'s controller on the plant FMU ``plant_fmu`` at ``out``;
    its default experiment runs [0, ``t_end``] at the step ``dt``."""
    out = Path(out)
    if out.suffix != ".ssp":
        raise ValueError(f"SSP file {str(out)!r} must end with .ssp")
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="scara-cosim-ssp-") as folder:
        controller = export_controller(spec, Path(folder) / "controller.fmu")
        reference = export_reference(Path(folder) / "reference.fmu")
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.writestr(SSD_FILE, _xml(system_structure(t_end, dt, spec.label)))
            archive.writestr(PARAMETER_FILE, _xml(parameter_set(fp, t_perturb)))
            for name, path in (("plant", plant_fmu), ("controller", controller),
                               ("reference", reference)):
                archive.write(path, _SOURCES[name])
    return out
