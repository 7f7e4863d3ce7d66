"""An FMU's variables as ports: types, vector grouping, output timing and what may be set.

- Every FMI 2 type (Real, Integer, Enumeration, Boolean, String) and FMI 3 type (Float32/64,
  Int8 .. UInt64, Enumeration, Boolean, String, Binary) is a port with its own dtype
  (cosim.unit.Port): String ports carry Python str ("str"), Binary ports bytes ("bytes"),
  held in object arrays; they connect only to ports of their own type.
- Scalars named by the structured convention (`tau[1]` .. `tau[6]`, `W[1,1]` ..) form one
  vector port, row-major; an FMI 3 array variable (its `<Dimension>`s, a structural
  parameter's start for a `valueReference` dimension) is one vector port of all its elements.
- Output timing from ModelStructure: an output depends on inputs when its `dependencies`
  name an input, or when the attribute is absent and the FMU has inputs (FMI 2.0 2.2.8,
  FMI 3.0 2.4.8). A port is direct feedthrough if any of its elements is.
- What may be set before the run, after the standard's causality x variability x initial
  table (FMI 2.0 2.2.7, FMI 3.0 2.4.7.5): inputs; variables with initial exact or approx
  (start values of states such as a bouncing ball's h, parameters); never constants, the
  independent variable, calculated variables, or structural parameters that size arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from cosim.portnames import split_name
from cosim.unit import Port

DTYPES = {
    "Real": "float64", "Float64": "float64", "Float32": "float32", "Int8": "int8",
    "UInt8": "uint8", "Int16": "int16", "UInt16": "uint16", "Int32": "int32",
    "UInt32": "uint32", "Int64": "int64", "UInt64": "uint64", "Integer": "int32",
    "Boolean": "bool", "String": "str", "Binary": "bytes",
}  # fmt: skip
TEXT_TYPES = ("String", "Binary")  # moved one by one (no ctypes value arrays)


@dataclass(frozen=True)
class PortMap:
    """A port and its variables: value references in element order, the FMI type (one per
    port), and for outputs whether it depends on the inputs (direct feedthrough)."""

    port: Port
    vrs: tuple[int, ...]
    fmi_type: str
    feedthrough: bool = False


def dtype_of(v: Any, fmi_version: int) -> str:
    if v.type == "Enumeration":
        return "int32" if fmi_version == 2 else "int64"
    return DTYPES[v.type]


def shape_of(v: Any, md: Any) -> tuple[int, ...]:
    """The array shape of an FMI 3 variable (() for a scalar), from its Dimension elements."""
    dims = getattr(v, "dimensions", None) or []
    shape = []
    for d in dims:
        if d.start is not None:
            shape.append(int(d.start))
        else:
            ref = d.variable or next(
                x for x in md.modelVariables if x.valueReference == d.valueReference
            )
            shape.append(int(str(ref.start).split()[0]))
    return tuple(shape)


def start_values(v: Any, size: int, dtype: str) -> tuple[Any, ...]:
    """The variable's start as a tuple of `size` values in its own type (() if none)."""
    if v.start is None:
        return ()
    if v.type == "String":
        return (str(v.start),)
    if v.type == "Binary":
        return (bytes.fromhex(str(v.start)),)
    text = str(v.start).split() if isinstance(v.start, str) else [v.start]
    if dtype == "bool":
        return tuple(str(t).lower() in ("true", "1") for t in text)
    if dtype.startswith(("int", "uint")):
        return tuple(int(t) for t in text)
    return tuple(float(t) for t in text)


def depends_on_inputs(output: Any, inputs: set[str]) -> bool:
    deps = output.dependencies
    if deps is None:  # attribute absent: may depend on every input
        return bool(inputs)
    return any(d.name in inputs for d in deps)


def map_ports(md: Any, fmi_version: int, causalities: tuple[str, ...]) -> list[PortMap]:
    """Group the variables of the given causalities into typed vector ports (module doc)."""
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    direct = {u.variable.name for u in md.outputs if depends_on_inputs(u, inputs)}
    groups: dict[str, list[tuple[tuple[int, ...], Any]]] = {}
    for v in md.modelVariables:
        if v.causality not in causalities or v.type not in DTYPES and v.type != "Enumeration":
            continue
        base, idx = (v.name, ()) if getattr(v, "dimensions", None) else split_name(v.name)
        groups.setdefault(base, []).append((idx, v))
    out = []
    for base, members in groups.items():
        members.sort(key=lambda item: item[0])
        first = members[0][1]
        dtype = dtype_of(first, fmi_version)
        size = sum(math.prod(shape_of(v, md)) for _, v in members)
        unit = first.unit or (first.declaredType.unit if first.declaredType else None) or ""
        start: tuple[Any, ...] = ()
        if all(v.start is not None for _, v in members):
            start = tuple(x for _, v in members for x in start_values(v, size, dtype))
        port = Port(base, size, unit, first.description or "", start, dtype)
        vrs = tuple(v.valueReference for _, v in members)
        ft = any(v.name in direct for _, v in members)
        out.append(PortMap(port, vrs, first.type, ft))
    return out


def _initial(v: Any) -> str:
    """The `initial` attribute, with the standard's default where it is absent."""
    if v.initial:
        return v.initial
    if v.causality in ("parameter", "structuralParameter") or v.variability == "constant":
        return "exact"
    if v.causality in ("input", "independent"):
        return ""
    return "calculated"


def set_rule(v: Any, md: Any) -> str | None:
    """None if the variable may be given a value before the run; else the rule that forbids it."""
    if v.causality == "input":
        return None
    if v.causality == "independent":
        return "it is the independent variable (time), which the master sets"
    if v.variability == "constant":
        return "variability='constant': a constant cannot be set"
    initial = _initial(v)
    if initial == "calculated":
        return (
            f"causality={v.causality!r} with initial='calculated': the FMU computes it; only "
            "initial 'exact' or 'approx' can be set (FMI 2.0 2.2.7, FMI 3.0 2.4.7.5)"
        )
    if v.causality == "structuralParameter" and any(
        d.valueReference == v.valueReference
        for x in md.modelVariables
        for d in (getattr(x, "dimensions", None) or [])
    ):
        return "a structural parameter that sizes arrays (changing it needs configuration mode)"
    return None


def settable(md: Any, fmi_version: int) -> tuple[list[PortMap], dict[str, str]]:
    """The non-input variables a scenario may set (typed ports, by name) and, for every other
    variable that is not an input, the rule that forbids setting it."""
    allowed: list[Any] = []
    forbidden: dict[str, str] = {}
    for v in md.modelVariables:
        if v.causality == "input":
            continue
        rule = set_rule(v, md)
        if rule is None and v.type not in DTYPES and v.type != "Enumeration":
            rule = f"type {v.type} is not supported"
        if rule is not None:
            base = v.name if getattr(v, "dimensions", None) else split_name(v.name)[0]
            forbidden.setdefault(base, rule)
        else:
            allowed.append(v)
    maps = _group(md, fmi_version, allowed)
    names = {m.port.name for m in maps}
    return maps, {k: r for k, r in forbidden.items() if k not in names}


def _group(md: Any, fmi_version: int, variables: list[Any]) -> list[PortMap]:
    class _View:  # the model description restricted to these variables
        modelVariables = variables
        outputs: list[Any] = []

    keep = {v.causality for v in variables}
    return (
        [m for c in sorted(keep) for m in map_ports(_View, fmi_version, (c,))] if variables else []
    )
