"""`cosim describe NAME`: the options, ports and parameters of a unit kind or a controller, as a
user writing a scenario needs them (names, sizes, units, defaults, what they mean).
`cosim describe path/to/model.fmu` shows an FMU's ports with their FMI types, units, start
values, causality and output timing, what may be set and the rule for what may not.

A kind's options are printed from the same schema that checks `units.<name>.options`
(cosim.kind, cosim.scenario.options), so what describe shows is what validate accepts.
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Any

from controllers import registry
from controllers.build_options import given
from cosim.errors import ScenarioError, UsageError
from cosim.scenario.options import convert_options, option_rows
from cosim.scenario.preflight import build_unit
from cosim.scenario.schema import UnitConfig
from cosim.scenario.strict import Problems
from cosim.unit import Port, UnitDescription
from cosim.units.controller import ControllerUnit
from cosim.units.kinds import KINDS

OptionRows = list[tuple[str, str, str, str]]


def describe_name(
    name: str, options: dict[str, Any] | None = None
) -> tuple[str, UnitDescription, OptionRows | None]:
    """(title, ports, option rows) of a registry controller (built with `options` as its build
    options) or of a unit kind (built with `options` as its options)."""
    if name in registry.names():
        schema = registry.build_options(name)
        problems = Problems("cosim describe --option")
        build = convert_options(schema, options or {}, "build", problems)
        if problems:
            raise ScenarioError(problems)
        step = registry.factory(name)(**given(build))
        state = ", ".join(f"{p.name}[{p.size}]" if p.size > 1 else p.name for p in step.state)
        title = (
            f"controller {name}: {step.description}\n"
            f"scenario: kind: controller, controller: {name}; the unit's period sets dt\n"
            f"internal state ({step.n_x}): {state or 'unnamed'}"
        )
        return title, ControllerUnit(name, step).describe(), option_rows(schema)
    if name in KINDS:
        if name in ("controller", "fmu"):
            raise UsageError(f"describe a controller by its name ({', '.join(registry.names())})")
        kind = KINDS[name]
        problems = Problems("cosim describe --option")
        cfg = UnitConfig(kind=name, options=options or {})
        unit = build_unit(name, cfg, Path.cwd(), 1e-3, problems)
        if unit is None:
            raise ScenarioError(problems)
        return f"unit kind {name}: {kind.summary}", unit.describe(), option_rows(kind.options)
    known = ", ".join(registry.names() + list(KINDS))
    raise UsageError(f"nothing named {name!r}; controllers, unit kinds or an .fmu file: {known}")


def describe_fmu(path: Path) -> str:
    """The text `cosim describe model.fmu` prints (FmuFileError for an unusable file)."""
    from cosim.units.fmu import FmuUnit

    unit = FmuUnit(path.stem, path)
    desc, md = unit.describe(), unit.md
    by_name = {v.name: v for v in md.modelVariables}
    cs = md.coSimulation
    out = [
        f"FMU {path.name}: {md.description or md.modelName} (FMI {md.fmiVersion} co-simulation, "
        f"model {md.modelName})",
        f"scenario: kind: fmu, path: {path.name}  (feedthrough: true/false overrides the timing)",
        f"capabilities: state get/set {'yes' if unit.supports_state else 'no'}, serialize "
        f"{'yes' if unit.supports_serialize else 'no'}, variable step "
        f"{'yes' if cs.canHandleVariableCommunicationStepSize else 'no'}"
        + (", early return yes" if unit.early_return else "")
        + (
            ", asynchronous steps yes" if unit.fmi_version == 2 and cs.canRunAsynchronuously else ""
        ),
    ]
    if unit.clocks:
        out.append("clocks (event mode: activated by the master at each tick):")
        out += [
            f"  {c.name:14s} input, periodic every {c.interval_ns / 1e9:g} s from "
            f"{c.shift_ns / 1e9:g} s after the start"
            for c in unit.clocks
        ]
    for label, ports in (("inputs", desc.inputs), ("outputs", desc.outputs)):
        out.append(f"{label}:" if ports else f"{label}: none")
        for p in ports:
            timing = ""
            if label == "outputs":
                timing = "at t + dt (depends on no input)" if desc.is_state_output(p.name) else (
                    "at t (depends on inputs)"
                )  # fmt: skip
            out.append(_fmu_row(p, _variable(by_name, p.name), timing))
    out.append("parameters and start values (units.<name>.parameters):" if desc.parameters
               else "parameters and start values: none")  # fmt: skip
    out += [_fmu_row(p, _variable(by_name, p.name), "") for p in desc.parameters]
    if desc.unsettable:
        out.append("not settable:")
        out += [f"  {name:14s} {rule}" for name, rule in desc.unsettable.items() if name != "time"]
    return "\n".join(out)


def _variable(by_name: dict[str, Any], port: str) -> Any:
    return by_name.get(port) or by_name.get(f"{port}[1]") or by_name.get(f"{port}[1,1]")


def _fmu_row(p: Port, v: Any, timing: str) -> str:
    shape = f"{p.name}[{p.size}]" if p.size > 1 else p.name
    initial = v.initial if v.initial and v.causality != "input" else ""
    rule = f"{v.causality}, {v.variability}" + (f", initial {initial}" if initial else "")
    start = ""
    if p.start:
        values = ["0x" + x.hex() if isinstance(x, bytes) else str(x) for x in p.start]
        start = "start " + (values[0] if len(set(values)) == 1 else "[" + ", ".join(values) + "]")
    tail = "  ".join(x for x in (timing, start) if x)
    return f"  {shape:14s} {p.dtype:8s} {p.unit or '-':6s} {rule:36s} {tail}".rstrip()


def _rows(ports: tuple[Port, ...], with_default: bool) -> list[str]:
    lines = []
    for p in ports:
        shape = f"{p.name}[{p.size}]" if p.size > 1 else p.name
        default = ""
        if with_default:
            values = p.start_value()
            same = bool((values == values[0]).all()) if values.size else True
            default = f"{values[0]:g}" if same else "[" + ", ".join(f"{v:g}" for v in values) + "]"
        tail = f"  (default {default})" if with_default else ""
        lines.append(f"  {shape:18s} {p.unit or '-':10s} {p.description}{tail}")
    return lines


def _option_lines(rows: OptionRows) -> list[str]:
    lines = []
    indent = " " * 21
    for name, text, default, doc in rows:
        lines.append(f"  {name:18s} {doc}")
        lines += textwrap.wrap(
            f"{text}; default {default}",
            100,
            initial_indent=indent,
            subsequent_indent=indent + "  ",
            break_on_hyphens=False,
        )
    return lines


def format_description(title: str, desc: UnitDescription, options: OptionRows | None = None) -> str:
    timing = (
        "outputs at t from inputs at t (feedthrough)"
        if desc.feedthrough
        else "outputs at t + dt from its state (no feedthrough: breaks loops)"
    )
    out = [title, f"output timing: {timing}"]
    if options is not None:
        key = "build" if desc.kind == "controller" else "options"
        out.append(f"{key} (units.<name>.{key}):" if options else f"{key}: none")
        out += _option_lines(options)
    for label, ports, defaults in (
        ("inputs", desc.inputs, False),
        ("outputs", desc.outputs, False),
        ("parameters (units.<name>.parameters)", desc.parameters, True),
    ):
        out.append(f"{label}:" if ports else f"{label}: none")
        out += _rows(ports, defaults)
    return "\n".join(out)
