"""A controller FMU's variable map without an FMU: its grammar, its checks word for word, exact arithmetic, and SSP systems read."""

import copy
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from scara_cosim.app.export.ssp import system_structure
from scara_cosim.fmi.ssp_map import SSC_NAMESPACE, SSD_NAMESPACE, ssd_map
from scara_cosim.fmi.map_forms import as_variable_map
from scara_cosim.fmi.variable_map import (Conversion, VariableMap, VariableMapError,
                                          map_from_table, parse_map, wire)
from scara_cosim.model.controller_interface import (CONTROLLER_INPUT_NAMES, MEASURED_NAMES,
                                                    REFERENCE_NAMES)

DEGREE = 57.29577951308232
GRAMMAR = ("must look like FMU_INPUT=[FACTOR*]INTERFACE_INPUT[+OFFSET] or "
           "TORQUE=[FACTOR*]FMU_OUTPUT[+OFFSET], e.g. theta1=57.29577951308232*q1 or "
           "tau1=-1*Out1")

PARSED = {
    "theta1=q1": ("theta1", "q1", 1.0, 0.0),
    " theta1 = 57.29577951308232 * q1 ": ("theta1", "q1", DEGREE, 0.0),
    "theta1=q1*57.29577951308232": ("theta1", "q1", DEGREE, 0.0),
    "tau1=-1*Out1": ("tau1", "Out1", -1.0, 0.0),
    "tau1=-Out1": ("tau1", "Out1", -1.0, 0.0),
    "u[1]=2.5e-1*joint.q-3": ("u[1]", "joint.q", 0.25, -3.0),
    "In1=q1+0.5": ("In1", "q1", 1.0, 0.5),
    "In1=-2*q1+1E3": ("In1", "q1", -2.0, 1000.0),
}


@pytest.mark.parametrize("text", list(PARSED))
def test_an_entry_is_target_factor_source_offset_and_its_text_reads_back(text):
    (entry,) = parse_map(text).entries
    assert (entry.target, entry.source, entry.factor, entry.offset) == PARSED[text]
    assert parse_map(entry.text) == VariableMap((entry,))


REFUSED = {
    "theta1": f"--map: entry 'theta1' {GRAMMAR}",
    "=q1": f"--map: entry '=q1' {GRAMMAR}",
    "theta1=q1+q2": f"--map: entry 'theta1=q1+q2' {GRAMMAR}",
    "theta1=q1=q2": f"--map: entry 'theta1=q1=q2' {GRAMMAR}",
    "theta1=2*q1*3": "--map: entry 'theta1=2*q1*3' has two factors; give one",
    "theta1=0*q1": "map entry 'theta1=0*q1': the factor 0 must be finite and not zero",
    "theta1=inf*q1": "map entry 'theta1=inf*q1': the factor inf must be finite and not zero",
    "theta1=q1+nan": "map entry 'theta1=q1+nan': the offset nan must be finite",
    " , ": "--map ' , ' has no entry; it must look like FMU_INPUT=[FACTOR*]INTERFACE_INPUT"
           "[+OFFSET] or TORQUE=[FACTOR*]FMU_OUTPUT[+OFFSET]",
}


@pytest.mark.parametrize("text", list(REFUSED))
def test_an_entry_outside_the_grammar_is_refused_naming_it(text):
    with pytest.raises(VariableMapError) as raised:
        parse_map(text)
    assert str(raised.value) == REFUSED[text]


FMU_IN, FMU_OUT = ("In1", "In2", "q2"), ("Out1", "Out2")
WIRING_REFUSED = {
    "Foo=q1": "map entry 'Foo=q1': 'Foo' is neither an input of the FMU (its inputs are "
              "['In1', 'In2', 'q2']) nor a torque ['tau1', 'tau2']",
    "In1=theta1": "map entry 'In1=theta1': 'theta1' is not one of the interface's inputs "
                  f"{list(CONTROLLER_INPUT_NAMES)}",
    "tau1=Out9": "map entry 'tau1=Out9': 'Out9' is not an output of the FMU; its outputs are "
                 "['Out1', 'Out2']",
    "Out1=tau1": "map entry 'Out1=tau1': Out1 is an output of the FMU and tau1 the torque it "
                 "gives: the left side is where the value goes, write 'tau1=Out1'",
    "q1=In1": "map entry 'q1=In1': In1 is the FMU's input: the left side is where the value "
              "goes, write 'In1=q1'",
    "In1=q1,In1=q2": "the map names In1 twice: 'In1=q1' and 'In1=q2'",
    "In1=q1,In2=q1": "map entries 'In1=q1' and 'In2=q1' both read q1; each value feeds one "
                     "variable",
    "In1=q1,tau1=Out1,tau2=Out2": "input 'In2' is not one of the interface's inputs "
                                  f"{list(CONTROLLER_INPUT_NAMES)}; no map entry names it "
                                  "(--map In2=q1, say)",
    "In1=q1,In2=qd1,tau1=Out1": "it has no output 'tau2'; a controller FMU must declare the "
                                "outputs ['tau1', 'tau2'], or a map entry names the output "
                                "each comes from (its outputs are ['Out1', 'Out2']: --map "
                                "tau2=NAME)",
}


@pytest.mark.parametrize("text", list(WIRING_REFUSED))
def test_a_map_that_does_not_fit_the_fmu_is_refused_word_for_word(text):
    with pytest.raises(VariableMapError) as raised:
        wire(parse_map(text), FMU_IN, FMU_OUT)
    assert str(raised.value) == WIRING_REFUSED[text]


def test_a_fitting_map_wires_every_input_and_both_torques_in_the_fmus_order():
    wiring = wire(parse_map("tau2=-1*Out2,In2=57.29577951308232*q1,In1=qd2+1,tau1=Out1"),
                  FMU_IN, FMU_OUT)
    assert wiring.inputs == (Conversion("In1", "qd2", 1.0, 1.0),
                             Conversion("In2", "q1", DEGREE, 0.0), Conversion("q2", "q2"))
    assert wiring.torques == (Conversion("tau1", "Out1"), Conversion("tau2", "Out2", -1.0))
    assert wiring.output_names == ("Out1", "Out2") and not wiring.identity
    assert wire(None, ("q1", "x"), ("tau1", "tau2", "extra")).identity


def test_a_rename_and_a_sign_are_exact_and_a_zero_offset_is_not_added():
    rng = np.random.default_rng(3)
    values = rng.standard_normal(1000) * 10.0 ** rng.uniform(-300, 300, 1000)
    values = np.concatenate([values, [0.0, -0.0, 5e-324, -1e308]])
    flip = Conversion("tau1", "Out1", -1.0)
    assert np.array_equal([flip.apply(v) for v in values], -values)
    assert np.array_equal([Conversion("a", "b").apply(v) for v in values], values)
    assert np.signbit(Conversion("a", "b").apply(-0.0))  # 0.0 would be added as +0.0
    shifted = Conversion("a", "b", DEGREE, 2.0)
    assert [shifted.apply(v) for v in values[:5]] == [v * DEGREE + 2.0 for v in values[:5]]


def test_a_toml_table_and_the_forms_python_takes_give_the_same_map():
    text = "theta1=57.29577951308232*q1,tau1=-1.0*Out1"
    table = map_from_table({"theta1": "57.29577951308232*q1", "tau1": "-Out1"}, "[map]")
    assert table == parse_map(text) == as_variable_map(text) == as_variable_map(table)
    assert table.text == text and as_variable_map(None) is None and as_variable_map({}) is None
    with pytest.raises(VariableMapError, match=r"^\[map\]\.theta1 = 57.3 must be a string"):
        map_from_table({"theta1": 57.3}, "[map]")


# -- SSP systems ---------------------------------------------------------------------------

def _ssd(tag):
    return f"{{{SSD_NAMESPACE}}}{tag}"


def _users_system(renames, transforms=(), drop=()):
    """The project's exported SSD with the controller's connectors renamed and linear
    transformations added: what another tool writes for a controller FMU of its own."""
    root = copy.deepcopy(system_structure(13.0, 1e-3, "mine"))
    for component in root.iter(_ssd("Component")):
        for connector in component.iter(_ssd("Connector")):
            if component.get("name") == "controller":
                connector.set("name", renames.get(connector.get("name"), connector.get("name")))
    connections = root.find(f"{_ssd('System')}/{_ssd('Connections')}")
    for c in list(connections):
        for end in ("start", "end"):
            if c.get(f"{end}Element") == "controller":
                c.set(f"{end}Connector", renames.get(c.get(f"{end}Connector"),
                                                     c.get(f"{end}Connector")))
        if c.get("endConnector") in drop:
            connections.remove(c)
        key = c.get("endConnector")
        if key in dict(transforms):
            factor, offset = dict(transforms)[key]
            ET.SubElement(c, f"{{{SSC_NAMESPACE}}}LinearTransformation",
                          factor=repr(factor), offset=repr(offset))
    return root


def test_the_ssd_the_export_writes_reads_back_as_the_interface_itself():
    found = ssd_map(system_structure(13.0, 1e-3, "PD"), "exported.ssd")
    assert [(e.source, e.factor, e.offset) for e in found.entries] == [
        (n, 1.0, 0.0) for n in MEASURED_NAMES + REFERENCE_NAMES + ("tau1", "tau2")]
    wiring = wire(found, CONTROLLER_INPUT_NAMES, ("tau1", "tau2"))
    assert wiring.identity and len(wiring.inputs) == len(CONTROLLER_INPUT_NAMES)


def test_a_users_ssd_gives_its_connections_and_transformations_as_the_map():
    root = _users_system({"q1": "theta1", "tau1": "Out1"},
                         transforms=[("theta1", (DEGREE, 0.0)), ("tau1", (-1.0, 0.5))])
    entries = {e.target: e for e in ssd_map(root, "user.ssd").entries}
    assert entries["theta1"] == Conversion("theta1", "q1", DEGREE, 0.0)
    assert entries["tau1"] == Conversion("tau1", "Out1", -1.0, 0.5)
    assert entries["q1d"] == Conversion("q1d", "q1d")


def test_an_ssd_that_does_not_wire_the_torques_or_joins_units_is_refused():
    with pytest.raises(VariableMapError) as raised:
        ssd_map(_users_system({}, drop=("tau2",)), "user.ssd")
    assert str(raised.value) == ("user.ssd: 0 connections end at a connector 'tau2'; the "
                                 "plant's tau2 must be the end of exactly one")
    root = _users_system({"q1": "theta1"})
    for component in root.iter(_ssd("Component")):
        for connector in component.iter(_ssd("Connector")):
            if (component.get("name"), connector.get("name")) in (("plant", "q1"),
                                                                  ("controller", "theta1")):
                connector.find(f"{{{SSC_NAMESPACE}}}Real").set(
                    "unit", "rad" if connector.get("name") == "q1" else "deg")
    with pytest.raises(VariableMapError) as raised:
        ssd_map(root, "user.ssd")
    assert str(raised.value) == (
        "user.ssd: connection plant.q1 -> controller.theta1 joins units rad and deg; the unit "
        "conversion SSP implies is not applied here: give it as an ssc:LinearTransformation "
        "(or set suppressUnitConversion=\"true\")")
