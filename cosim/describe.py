"""`cosim describe NAME`: the ports and parameters of a unit kind or a controller, as a user
writing a scenario needs them (names, sizes, units, defaults, what they mean)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from cosim.errors import UsageError
from cosim.unit import Port, UnitDescription


def describe_name(name: str, options: dict[str, Any] | None = None) -> tuple[str, UnitDescription]:
    """(title, description) of a registry controller or a unit kind built with `options`."""
    from controllers import registry
    from cosim.scenario.schema import UnitConfig
    from cosim.units.controller import ControllerUnit
    from cosim.units.kinds import KINDS, build_unit

    if name in registry.names():
        step = registry.factory(name)(**(options or {}))
        title = f"controller {name}: {step.description} (scenario: kind: controller)"
        return title, ControllerUnit(name, step).describe()
    if name in KINDS:
        if name in ("controller", "fmu"):
            raise UsageError(f"describe a controller by its name ({', '.join(registry.names())})")
        unit = build_unit(name, UnitConfig(kind=name, options=options or {}), Path.cwd())
        return f"unit kind {name}: {KINDS[name].summary}", unit.describe()
    known = ", ".join(registry.names() + list(KINDS))
    raise UsageError(f"nothing named {name!r}; controllers and unit kinds: {known}")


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


def format_description(title: str, desc: UnitDescription) -> str:
    timing = (
        "outputs at t from inputs at t (feedthrough)"
        if desc.feedthrough
        else "outputs at t + dt from its state (no feedthrough: breaks loops)"
    )
    out = [title, f"output timing: {timing}"]
    for label, ports, defaults in (
        ("inputs", desc.inputs, False),
        ("outputs", desc.outputs, False),
        ("parameters (units.<name>.parameters)", desc.parameters, True),
    ):
        out.append(f"{label}:" if ports else f"{label}: none")
        out += _rows(ports, defaults)
    return "\n".join(out)
