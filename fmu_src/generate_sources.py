"""Generate both FMUs' modelDescription.xml (FMI 2.0, 3.0) and C variable tables from the TOML."""

from __future__ import annotations

import argparse
import hashlib
import sys
import tomllib
import uuid
from pathlib import Path
from xml.sax.saxutils import quoteattr

# Friction switches are the only state events: one indicator per joint.
NUMBER_OF_EVENT_INDICATORS = 2
LOG_CATEGORIES = (
    ("logEvents", "Mode switches of the friction model (stick, slip) and the FP switch"),
    ("logStatusWarning", "Warnings"),
    ("logStatusDiscard", "Steps that could not be completed (the state left its valid region)"),
    ("logStatusError", "Errors: bad arguments, bad values, wrong call order"),
    ("logAll", "Everything above"),
)
# Which knowns each derivative and output depends on (names; turned into indices).
DEPENDENCIES = {
    "q1": ("q1",), "q2": ("q2",), "qd1": ("qd1",), "qd2": ("qd2",),
    "x": ("q1", "q2"), "y": ("q1", "q2"),
    "der(q1)": ("qd1",), "der(q2)": ("qd2",),
    "der(qd1)": ("tau1", "tau2", "q2", "qd1", "qd2"),
    "der(qd2)": ("tau1", "tau2", "q2", "qd1", "qd2"),
}


# FMI 3.0 only: which parameters each derivative and output depends on (FMI 3.0 counts
# parameters among the knowns of a dependency list, FMI 2.0 does not).
PARAMETER_DEPENDENCIES = {
    "x": ("l1", "l2"), "y": ("l1", "l2"),
    "der(qd1)": ("FP", "M11_0", "M11_c2", "M12_0", "M12_c2", "M22_0", "C11_0", "C11_s2",
                 "C12_s2", "C21_s2", "C22_0", "fc1", "fc2", "friction_eps"),
}
PARAMETER_DEPENDENCIES["der(qd2)"] = PARAMETER_DEPENDENCIES["der(qd1)"]


def fmi3_extra_variables() -> list[dict]:
    """The variables FMI 3.0 needs beyond plant_variables.toml, value references after its own.

    FMI 3.0 requires one independent variable, and an event indicator is a variable there.
    """
    extra = [{"name": "time", "causality": "independent", "variability": "continuous",
              "unit": "s", "description": "Simulation time"}]
    extra += [{"name": f"z{j}", "causality": "local", "variability": "continuous",
               "event_indicator": True,
               "description": f"Event indicator of joint {j}: > 0 between friction mode "
                              "switches of that joint (see docs/fmu.md)"}
              for j in range(1, NUMBER_OF_EVENT_INDICATORS + 1)]
    return extra


def load(path: Path) -> tuple[dict, list[dict], str]:
    raw = path.read_bytes()
    data = tomllib.loads(raw.decode("utf-8"))
    digest = hashlib.sha256(raw).hexdigest()
    return data["model"], data["variable"], digest


def c_identifier(name: str) -> str:
    return name.replace("der(", "der_").replace(")", "").replace(".", "_")


def initial_of(var: dict) -> str | None:
    if var["causality"] == "input":
        return None
    if var["causality"] == "parameter" or var.get("state"):
        return "exact"
    return "calculated"


def model_description(model: dict, variables: list[dict], guid: str, sources: list[str]) -> str:
    index = {v["name"]: i + 1 for i, v in enumerate(variables)}
    units = sorted({v["unit"] for v in variables})
    files = "".join(f'      <File name="{s}"/>\n' for s in sources)
    caps = ('canGetAndSetFMUstate="true" canSerializeFMUstate="true" '
            'providesDirectionalDerivative="true"')
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<fmiModelDescription fmiVersion="2.0" modelName="{model["name"]}" guid="{guid}"',
        f'  description={quoteattr(model["description"])} version="{model["version"]}"',
        '  generationTool="scara-cosim fmu_src/generate_sources.py" variableNamingConvention="structured"',
        f'  numberOfEventIndicators="{NUMBER_OF_EVENT_INDICATORS}">',
        f'  <ModelExchange modelIdentifier="{model["name"]}" {caps}>',
        f'    <SourceFiles>\n{files}    </SourceFiles>',
        '  </ModelExchange>',
        f'  <CoSimulation modelIdentifier="{model["name"]}" {caps}',
        '    canHandleVariableCommunicationStepSize="true">',
        f'    <SourceFiles>\n{files}    </SourceFiles>',
        '  </CoSimulation>',
        '  <UnitDefinitions>',
    ]
    out += [f'    <Unit name="{u}"/>' for u in units]
    out += ['  </UnitDefinitions>', '  <LogCategories>']
    out += [f'    <Category name="{n}" description={quoteattr(d)}/>' for n, d in LOG_CATEGORIES]
    out += ['  </LogCategories>',
            '  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.001"/>',
            '  <ModelVariables>']
    for vr, v in enumerate(variables):
        attrs = [f'name="{v["name"]}"', f'valueReference="{vr}"',
                 f'causality="{v["causality"]}"', f'variability="{v["variability"]}"']
        initial = initial_of(v)
        if initial is not None:
            attrs.append(f'initial="{initial}"')
        attrs.append(f'description={quoteattr(v["description"])}')
        real = [f'unit="{v["unit"]}"']
        if "start" in v and initial != "calculated":
            real.append(f'start="{float(v["start"])!r}"')
        if "derivative_of" in v:
            real.append(f'derivative="{index[v["derivative_of"]]}"')
        if "min" in v:
            real.append(f'min="{float(v["min"])!r}"')
        elif "min_exclusive" in v:
            real.append(f'min="{float(v["min_exclusive"])!r}"')
        out.append(f'    <!-- index {vr + 1} -->')
        out.append(f'    <ScalarVariable {" ".join(attrs)}>')
        out.append(f'      <Real {" ".join(real)}/>')
        out.append('    </ScalarVariable>')
    out += ['  </ModelVariables>', '  <ModelStructure>', '    <Outputs>']

    def unknown(name: str, with_deps: bool = True) -> str:
        if not with_deps:
            return f'      <Unknown index="{index[name]}"/>'
        deps = " ".join(str(index[d]) for d in DEPENDENCIES[name])
        return f'      <Unknown index="{index[name]}" dependencies="{deps}"/>'

    outputs = [v["name"] for v in variables if v["causality"] == "output"]
    derivatives = [v["name"] for v in variables if "derivative_of" in v]
    out += [unknown(n) for n in outputs]
    out += ['    </Outputs>', '    <Derivatives>']
    out += [unknown(n) for n in derivatives]
    out += ['    </Derivatives>', '    <InitialUnknowns>']
    initial_unknowns = [v["name"] for v in variables
                        if v["causality"] in ("output", "local") and initial_of(v) == "calculated"]
    out += [unknown(n, with_deps=False) for n in sorted(initial_unknowns, key=index.get)]
    out += ['    </InitialUnknowns>', '  </ModelStructure>', '</fmiModelDescription>', '']
    return "\n".join(out)


def _fmi3_variable(vr: int, v: dict, vr_of: dict[str, int]) -> str:
    attrs = [f'name="{v["name"]}"', f'valueReference="{vr}"', f'causality="{v["causality"]}"',
             f'variability="{v["variability"]}"']
    initial = initial_of(v) if v["causality"] != "independent" else None
    if initial is not None:
        attrs.append(f'initial="{initial}"')
    attrs.append(f'description={quoteattr(v["description"])}')
    if "unit" in v:
        attrs.append(f'unit="{v["unit"]}"')
    if "start" in v and initial != "calculated":
        attrs.append(f'start="{float(v["start"])!r}"')
    if "derivative_of" in v:
        attrs.append(f'derivative="{vr_of[v["derivative_of"]]}"')
    if "min" in v:
        attrs.append(f'min="{float(v["min"])!r}"')
    elif "min_exclusive" in v:
        attrs.append(f'min="{float(v["min_exclusive"])!r}"')
    return f'    <Float64 {" ".join(attrs)}/>'


def _fmi3_structure(variables: list[dict], vr_of: dict[str, int]) -> list[str]:
    def unknown(tag: str, name: str, with_deps: bool = True) -> str:
        if not with_deps:
            return f'    <{tag} valueReference="{vr_of[name]}"/>'
        knowns = DEPENDENCIES[name] + PARAMETER_DEPENDENCIES.get(name, ())
        deps = " ".join(str(vr_of[d]) for d in sorted(knowns, key=vr_of.get))
        return f'    <{tag} valueReference="{vr_of[name]}" dependencies="{deps}"/>'

    out = [unknown("Output", v["name"]) for v in variables if v["causality"] == "output"]
    out += [unknown("ContinuousStateDerivative", v["name"])
            for v in variables if "derivative_of" in v]
    # event indicators are not initial unknowns (FMI 3.0: they are for debugging only)
    out += [unknown("InitialUnknown", v["name"], with_deps=False) for v in variables
            if v["causality"] in ("output", "local") and not v.get("event_indicator")
            and initial_of(v) == "calculated"]
    out += [f'    <EventIndicator valueReference="{vr_of[v["name"]]}"/>'
            for v in variables if v.get("event_indicator")]
    return out


def model_description_fmi3(model: dict, variables: list[dict], token: str) -> str:
    """The FMI 3.0 modelDescription.xml: the same variables, value references and structure
    as the FMI 2.0 one, plus the variables of :func:`fmi3_extra_variables`."""
    every = variables + fmi3_extra_variables()
    vr_of = {v["name"]: vr for vr, v in enumerate(every)}
    caps = ('canGetAndSetFMUState="true" canSerializeFMUState="true" '
            'providesDirectionalDerivatives="true"')
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<fmiModelDescription fmiVersion="3.0" modelName="{model["name"]}"',
        f'  instantiationToken="{token}"',
        f'  description={quoteattr(model["description"])} version="{model["version"]}"',
        '  generationTool="scara-cosim fmu_src/generate_sources.py"',
        '  variableNamingConvention="structured">',
        f'  <ModelExchange modelIdentifier="{model["name"]}" {caps}/>',
        f'  <CoSimulation modelIdentifier="{model["name"]}" {caps}',
        '    canHandleVariableCommunicationStepSize="true"/>',
        '  <UnitDefinitions>',
    ]
    out += [f'    <Unit name="{u}"/>' for u in sorted({v["unit"] for v in every if "unit" in v})]
    out += ['  </UnitDefinitions>', '  <LogCategories>']
    out += [f'    <Category name="{n}" description={quoteattr(d)}/>' for n, d in LOG_CATEGORIES]
    out += ['  </LogCategories>',
            '  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.001"/>',
            '  <ModelVariables>']
    out += [_fmi3_variable(vr, v, vr_of) for vr, v in enumerate(every)]
    out += ['  </ModelVariables>', '  <ModelStructure>']
    out += _fmi3_structure(every, vr_of)
    out += ['  </ModelStructure>', '</fmiModelDescription>', '']
    return "\n".join(out)


def build_description(model: dict, sources: list[str]) -> str:
    """sources/buildDescription.xml of the FMI 3.0 FMU (FMI 3.0 lists sources there)."""
    files = "".join(f'      <SourceFile name="{s}"/>\n' for s in sources)
    return ('<?xml version="1.0" encoding="UTF-8"?>\n<fmiBuildDescription fmiVersion="3.0">\n'
            f'  <BuildConfiguration modelIdentifier="{model["name"]}">\n'
            f'    <SourceFileSet language="C99">\n{files}    </SourceFileSet>\n'
            '  </BuildConfiguration>\n</fmiBuildDescription>\n')


def c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def c_header(model: dict, variables: list[dict], guid: str, fmi3_token: str) -> str:
    lines = [
        "/* Value references and variable tables of the SR-800 FMU. */",
        "/* Generated by fmu_src/generate_sources.py from plant_variables.toml: do not edit. */",
        "#ifndef SR800_VARIABLES_H",
        "#define SR800_VARIABLES_H",
        "",
        f'#define SR800_MODEL_IDENTIFIER "{model["name"]}"',
        f'#define SR800_GUID "{guid}"',
        f"#define SR800_NUM_VARIABLES {len(variables)}",
        f"#define SR800_NUM_EVENT_INDICATORS {NUMBER_OF_EVENT_INDICATORS}",
        "",
        "/* FMI 3.0 only: its instantiation token, and the variables it adds after these (the",
        "   independent variable, then one per event indicator). */",
        f'#define SR800_FMI3_INSTANTIATION_TOKEN "{fmi3_token}"',
        f"#define SR800_FMI3_VR_TIME {len(variables)}",
        f"#define SR800_FMI3_VR_EVENT_INDICATOR_0 {len(variables) + 1}",
        f"#define SR800_FMI3_NUM_VARIABLES {len(variables) + len(fmi3_extra_variables())}",
        "",
        "enum sr800_value_reference {",
    ]
    lines += [f"    SR800_VR_{c_identifier(v['name'])} = {vr}," for vr, v in enumerate(variables)]
    lines += [
        "};",
        "",
        "enum sr800_causality { SR800_INPUT, SR800_OUTPUT, SR800_PARAMETER, SR800_LOCAL };",
        "enum sr800_variability { SR800_CONTINUOUS, SR800_FIXED, SR800_TUNABLE };",
        "",
        "typedef struct {",
        "    const char *name;",
        "    const char *unit;",
        "    enum sr800_causality causality;",
        "    enum sr800_variability variability;",
        "    int is_state;",
        "    int has_start;",
        "    double start;",
        "    int has_min;          /* value >= min */",
        "    int has_min_exclusive; /* value > min */",
        "    double min;",
        "} Sr800VariableInfo;",
        "",
        "extern const Sr800VariableInfo sr800_variables[SR800_NUM_VARIABLES];",
        "",
        "#endif",
        "",
    ]
    return "\n".join(lines)


def c_tables(variables: list[dict]) -> str:
    causality = {"input": "SR800_INPUT", "output": "SR800_OUTPUT",
                 "parameter": "SR800_PARAMETER", "local": "SR800_LOCAL"}
    variability = {"continuous": "SR800_CONTINUOUS", "fixed": "SR800_FIXED",
                   "tunable": "SR800_TUNABLE"}
    lines = [
        "/* Variable table of the SR-800 FMU. */",
        "/* Generated by fmu_src/generate_sources.py from plant_variables.toml: do not edit. */",
        '#include "sr800_variables.h"',
        "",
        "const Sr800VariableInfo sr800_variables[SR800_NUM_VARIABLES] = {",
    ]
    for v in variables:
        has_min = "min" in v
        has_min_ex = "min_exclusive" in v
        low = v.get("min", v.get("min_exclusive", 0.0))
        lines.append(
            f"    {{{c_string(v['name'])}, {c_string(v['unit'])}, {causality[v['causality']]}, "
            f"{variability[v['variability']]}, {int(bool(v.get('state')))}, "
            f"{int('start' in v)}, {float(v.get('start', 0.0))!r}, "
            f"{int(has_min)}, {int(has_min_ex)}, {float(low)!r}}},")
    lines += ["};", ""]
    return "\n".join(lines)


def markdown_table(variables: list[dict]) -> str:
    """The variable table of docs/fmu.md (kept in step with this source by a test)."""
    rows = ["| value ref. | name | causality | variability | unit | start | description |",
            "|---|---|---|---|---|---|---|"]
    for vr, v in enumerate(variables):
        start = repr(float(v["start"])) if "start" in v else "(calculated)"
        rows.append(f"| {vr} | `{v['name']}` | {v['causality']} | {v['variability']} | "
                    f"{v['unit']} | {start} | {v['description']} |")
    return "\n".join(rows) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("variables", type=Path, help="plant_variables.toml")
    parser.add_argument("out_dir", type=Path, help="folder for the generated files")
    parser.add_argument("--source", action="append", default=[],
                        help="a C source file name to declare in modelDescription (repeat)")
    parser.add_argument("--fmi3-source", action="append", default=[],
                        help="a C source of the FMI 3.0 FMU (repeat); with at least one, also "
                             "write fmi3/modelDescription.xml and fmi3/buildDescription.xml")
    parser.add_argument("--markdown", action="store_true",
                        help="print the Markdown variable table instead of writing files")
    args = parser.parse_args(argv)
    model, variables, digest = load(args.variables)
    if args.markdown:
        sys.stdout.write(markdown_table(variables))
        return 0
    names = [v["name"] for v in variables + fmi3_extra_variables()]
    if len(set(names)) != len(names):
        print(f"duplicate variable names in {args.variables} (time, z1, z2 are FMI 3.0's)",
              file=sys.stderr)
        return 1
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "scara-cosim/" + digest)) + "}"
    token = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "scara-cosim/fmi3/" + digest)) + "}"
    args.out_dir.mkdir(parents=True, exist_ok=True)
    sources = sorted(set(args.source) | {"sr800_variables.c"})
    files = {
        "modelDescription.xml": model_description(model, variables, guid, sources),
        "sr800_variables.h": c_header(model, variables, guid, token),
        "sr800_variables.c": c_tables(variables),
    }
    if args.fmi3_source:
        fmi3_sources = sorted(set(args.fmi3_source) | {"sr800_variables.c"})
        files["fmi3/modelDescription.xml"] = model_description_fmi3(model, variables, token)
        files["fmi3/buildDescription.xml"] = build_description(model, fmi3_sources)
        (args.out_dir / "fmi3").mkdir(exist_ok=True)
    # always written: their time stamps are what tells CMake (and scara_cosim.fmi.build) the
    # FMU is up to date with this generator and its source
    for name, text in files.items():
        (args.out_dir / name).write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
