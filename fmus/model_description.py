"""modelDescription.xml (FMI 2.0 and 3.0 co-simulation) written from a StepFunction's layout.

Value references follow the generic C core (fmus/src/afp_core.h): inputs, then outputs, then
parameters, one float64 scalar each, then `time` (declared in FMI 3 only). Vector ports use the
structured naming convention (`tau[1]` ... `tau[6]`); ports of size 1 keep their bare name.

Causality and variability:
- inputs: input, continuous (sampled by the FMU at t_k = k * dt);
- outputs: output, discrete, initial calculated (they change only at samples and hold between;
  at initialisation the FMU computes them from the inputs set and the initial state, so they
  are listed as initial unknowns and carry no start value);
- parameters: parameter, initial exact; `dt` is fixed (it defines the sample grid), the others
  tunable (a new value takes effect at the next sample).

The GUID / instantiationToken is a hash of `Function.serialize()` plus the whole layout
(names, sizes, units, start values, parameter defaults, initial state), so a binary and a
modelDescription from different builds never pair silently.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

from controllers.spec import StepFunction
from cosim.portnames import element_names
from cosim.unit import Port

GENERATION_TOOL = "afp-cosim fmus"

# SI base-unit exponents of the units the controllers use (FMI requires declaring each unit).
_BASE_UNITS: dict[str, dict[str, int]] = {
    "s": {"s": 1},
    "m": {"m": 1},
    "kg": {"kg": 1},
    "rad": {"rad": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "1/s": {"s": -1},
    "Hz": {"s": -1},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "kg.m2": {"kg": 1, "m": 2},
}


@dataclass(frozen=True)
class Variable:
    """One float64 scalar of the FMU, in value-reference order."""

    name: str
    value_reference: int
    causality: str
    variability: str
    start: float
    unit: str = ""
    description: str = ""


def scalar_names(port: Port) -> list[str]:
    """`tau` of size 6 -> tau[1] .. tau[6]; a size-1 port keeps its name."""
    return element_names(port.name, port.size)


def variables(step: StepFunction) -> list[Variable]:
    """All variables except `time`, in value-reference order (u, y, p)."""
    out: list[Variable] = []
    groups = (
        (step.inputs, "input", lambda p: "continuous"),
        (step.outputs, "output", lambda p: "discrete"),
        (step.parameters, "parameter", lambda p: "fixed" if p.name == "dt" else "tunable"),
    )
    for ports, causality, variability in groups:
        for port in ports:
            starts = port.start_value()
            for name, start in zip(scalar_names(port), starts, strict=True):
                out.append(
                    Variable(
                        name,
                        len(out),
                        causality,
                        variability(port),
                        float(start),
                        port.unit,
                        port.description,
                    )
                )
    return out


def layout(step: StepFunction) -> dict:
    """Everything about the step function except its arithmetic, as JSON-able data."""

    def ports(ps: tuple[Port, ...]) -> list:
        return [[p.name, p.size, p.unit, [float(v) for v in p.start_value()]] for p in ps]

    return {
        "name": step.name,
        "inputs": ports(step.inputs),
        "outputs": ports(step.outputs),
        "parameters": ports(step.parameters),
        "initial_state": [float(v) for v in step.initial_state],
    }


def guid(step: StepFunction) -> str:
    """Deterministic GUID from the function's serialization and its layout."""
    h = hashlib.sha256()
    h.update(step.function.serialize().encode())
    h.update(json.dumps(layout(step), sort_keys=True).encode())
    d = h.hexdigest()
    return "{" + f"{d[0:8]}-{d[8:12]}-{d[12:16]}-{d[16:20]}-{d[20:32]}" + "}"


def _num(x: float) -> str:
    return repr(float(x))


def _units_xml(units: list[str]) -> list[str]:
    lines = ["  <UnitDefinitions>"]
    for u in units:
        base = _BASE_UNITS.get(u)
        if base:
            attrs = " ".join(f'{k}="{v}"' for k, v in base.items())
            lines.append(f"    <Unit name={quoteattr(u)}>")
            lines += [f"      <BaseUnit {attrs}/>", "    </Unit>"]
        else:
            lines.append(f"    <Unit name={quoteattr(u)}/>")
    lines.append("  </UnitDefinitions>")
    return lines


def _var_attrs(v: Variable) -> str:
    attrs = f'name={quoteattr(v.name)} valueReference="{v.value_reference}"'
    if v.description:
        attrs += f" description={quoteattr(v.description)}"
    return attrs + f' causality="{v.causality}" variability="{v.variability}"'


def model_description_xml(step: StepFunction, fmi_version: int, sources: list[str]) -> str:
    """The modelDescription.xml text for FMI 2 or 3 co-simulation."""
    if fmi_version not in (2, 3):
        raise ValueError(f"fmi_version must be 2 or 3, got {fmi_version}")
    vs = variables(step)
    units = sorted({v.unit for v in vs if v.unit} | {"s"})
    dt = float(step.default_parameters()[0])
    token = guid(step)
    desc = quoteattr(step.description)
    name = quoteattr(step.name)
    time_vr = len(vs)
    if fmi_version == 2:
        head = [
            '<?xml version="1.0" encoding="UTF-8"?>',
            f'<fmiModelDescription fmiVersion="2.0" modelName={name} guid="{token}"'
            f' description={desc} generationTool="{GENERATION_TOOL}"'
            ' variableNamingConvention="structured" numberOfEventIndicators="0">',
            f"  <CoSimulation modelIdentifier={name} canHandleVariableCommunicationStepSize="
            '"true" canGetAndSetFMUstate="true" canSerializeFMUstate="true"'
            ' canNotUseMemoryManagementFunctions="false">',
            "    <SourceFiles>",
            *[f"      <File name={quoteattr(s)}/>" for s in sources if s.endswith(".c")],
            "    </SourceFiles>",
            "  </CoSimulation>",
        ]
    else:
        head = [
            '<?xml version="1.0" encoding="UTF-8"?>',
            f'<fmiModelDescription fmiVersion="3.0" modelName={name}'
            f' instantiationToken="{token}" description={desc}'
            f' generationTool="{GENERATION_TOOL}" variableNamingConvention="structured">',
            f"  <CoSimulation modelIdentifier={name} canHandleVariableCommunicationStepSize="
            '"true" canGetAndSetFMUState="true" canSerializeFMUState="true"'
            ' hasEventMode="false" providesIntermediateUpdate="false"/>',
        ]
    lines = head + _units_xml(units)
    lines += [
        "  <LogCategories>",
        '    <Category name="logStatusError" description="errors"/>',
        '    <Category name="logStatusWarning" description="warnings"/>',
        '    <Category name="logAll" description="everything else"/>',
        "  </LogCategories>",
        f'  <DefaultExperiment startTime="0.0" stepSize="{_num(dt)}"/>',
        "  <ModelVariables>",
    ]
    lines += _variables_xml(vs, fmi_version, time_vr)
    lines += ["  </ModelVariables>", "  <ModelStructure>"]
    outputs = [v for v in vs if v.causality == "output"]
    if fmi_version == 2:
        # FMI 2: index is the 1-based position in ModelVariables.
        unknowns = [f'      <Unknown index="{v.value_reference + 1}"/>' for v in outputs]
        lines += ["    <Outputs>", *unknowns, "    </Outputs>"]
        lines += ["    <InitialUnknowns>", *unknowns, "    </InitialUnknowns>"]
    else:
        lines += [f'    <Output valueReference="{v.value_reference}"/>' for v in outputs]
        lines += [f'    <InitialUnknown valueReference="{v.value_reference}"/>' for v in outputs]
    lines += ["  </ModelStructure>", "</fmiModelDescription>", ""]
    return "\n".join(lines)


def _variables_xml(vs: list[Variable], fmi_version: int, time_vr: int) -> list[str]:
    lines = []
    for v in vs:
        unit = f" unit={quoteattr(v.unit)}" if v.unit else ""
        initial = {"input": "", "output": ' initial="calculated"'}.get(
            v.causality, ' initial="exact"'
        )
        start = "" if v.causality == "output" else f' start="{_num(v.start)}"'
        if fmi_version == 2:
            lines += [
                f"    <ScalarVariable {_var_attrs(v)}{initial}>",
                f"      <Real{start}{unit}/>",
                "    </ScalarVariable>",
            ]
        else:
            lines.append(f"    <Float64 {_var_attrs(v)}{initial}{start}{unit}/>")
    if fmi_version == 3:
        # FMI 2 leaves `time` out: it is optional there and FMI Library rejects it without start.
        lines.append(
            f'    <Float64 name="time" valueReference="{time_vr}" causality="independent"'
            ' variability="continuous" description="simulation time" unit="s"/>'
        )
    return lines
