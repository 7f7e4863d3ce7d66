"""Scenario section `events:`: a condition on signals, or a time, raised at an exact instant.

    events:
      branch2:
        when: norm(akf.pose[0:3] - E_at) <= tol      # evaluated at every instant of `period`
        constants: {E_at: [0.1, 0.2, 0.3], tol: 0.002}
        period: 34.483 ms                            # the 29 Hz grid (default time.step)
      late_start:
        at: 2 s                                      # raised at the first instant >= 2 s
      done:
        when: traj.done >= 1
        action: stop                                 # the run ends at that instant
      heavier:
        at: 1 s
        action: set                                  # from that instant on:
        set: {ref.amplitude: 0.2, plant.load: [0, 0, 5]}   # a parameter, an unconnected input

Each event becomes a built-in unit of that name (cosim.units.events.EventUnit) whose latched
outputs `raised` (0, then 1 from the raising instant on) and `at` (the raising time in s) are
ordinary signals: they connect to a `start` input (`branch2.raised -> traj.start`), cross
partitions like any other signal, and are recorded. Why a unit and not a side channel: the
master already delivers a unit's value at the exact instant to every reader, in one process or
across the link, so an event needs no machinery of its own and no wall clock.

`action: stop` ends the run at the raising instant: it is that run's last instant (final
state `terminated`, the event named in the manifest; see cosim.unit, early stop).
`action: set` changes parameters of `tunable` units (the built-in signal units) or
unconnected inputs (a connected one is set by its connection at every step) from the raising
instant on: the unit is wrapped (cosim.units.events.SetOnEvent) and fed the event's `raised`
through an ordinary connection, so it steps after the event, sees the change at that very
instant, and the change crosses partitions like any value. Checked before the run: the key
`unit.name`, the value's size, that the unit can take it.

Conditions are a small expression language parsed with Python's `ast` (nothing is eval'ed):
signals `unit.port`, components `unit.port[i]` and slices `[i:j]` (0-based, as Python),
constants by name, numbers, + - * /, norm() abs() max() min() and wrap() (angles into
[-pi, pi), for differences of Euler angles), comparisons < <= > >= and
`and` / `or`. A comparison must be between scalars (use norm, max, min or a component).
"""

from __future__ import annotations

import ast
import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from cosim.errors import CosimError
from cosim.scenario.schema import Duration, Scenario, Value
from cosim.scenario.strict import Problems, convert
from cosim.system import Connection, SystemStructure
from cosim.units.events import EventUnit, SetOnEvent, input_name


@dataclass
class EventConfig:
    when: str | None = None  # condition on signals (see the module docstring)
    at: Duration | None = (
        None  # a time: raised at the first instant >= at (with `when`: not before)
    )
    period: Duration | None = None  # instants at which it is evaluated (default time.step)
    constants: dict[str, Value] = field(default_factory=dict)  # names used in `when`
    action: str | None = None  # "stop": the run ends at the raising instant; "set": see `set`
    set: dict[str, Value] = field(default_factory=dict)  # unit.parameter/input -> new value


Env = dict[str, np.ndarray]
Expr = Callable[[Env], np.ndarray]
_FUNCS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "norm": lambda v: np.array([np.linalg.norm(v)]),
    "abs": np.abs,
    "max": lambda v: np.array([np.max(v)]),
    "min": lambda v: np.array([np.min(v)]),
    "wrap": lambda v: np.mod(v + np.pi, 2 * np.pi) - np.pi,  # angles into [-pi, pi)
}
_BIN = {ast.Add: np.add, ast.Sub: np.subtract, ast.Mult: np.multiply, ast.Div: np.divide}
_CMP = {ast.Lt: np.less, ast.LtE: np.less_equal, ast.Gt: np.greater, ast.GtE: np.greater_equal}


ACTIONS = (None, "stop", "set")


class ConditionError(CosimError, ValueError):
    """A condition that cannot be compiled; the message says which part and why."""


@dataclass
class Condition:
    """A compiled condition: `signals` [(unit, port)] it reads, `test(env) -> bool`."""

    text: str
    signals: list[tuple[str, str]]
    test: Callable[[Env], bool]


def compile_condition(text: str, sizes: dict[tuple[str, str], int], consts: Env) -> Condition:
    """Compile `text`; `sizes` gives every known output's size. ConditionError if wrong."""
    try:
        tree = ast.parse(text, mode="eval").body
    except SyntaxError as e:
        raise ConditionError(f"cannot parse {text!r}: {e.msg}") from None
    signals: list[tuple[str, str]] = []
    test = _bool(tree, sizes, consts, signals)
    return Condition(text, signals, test)


def _bool(node, sizes, consts, signals) -> Callable[[Env], bool]:
    if isinstance(node, ast.BoolOp):
        parts = [_bool(v, sizes, consts, signals) for v in node.values]
        if isinstance(node.op, ast.And):
            return lambda env: all(p(env) for p in parts)
        return lambda env: any(p(env) for p in parts)
    if isinstance(node, ast.Compare) and len(node.ops) == 1 and type(node.ops[0]) in _CMP:
        left, ls = _expr(node.left, sizes, consts, signals)
        right, rs = _expr(node.comparators[0], sizes, consts, signals)
        if ls != 1 or rs != 1:
            raise ConditionError(
                f"{ast.unparse(node)!r} compares vectors of sizes {ls} and {rs}; compare scalars "
                "(norm(...), max(...), min(...) or a component unit.port[i])"
            )
        op = _CMP[type(node.ops[0])]
        return lambda env: bool(op(left(env)[0], right(env)[0]))
    raise ConditionError(f"{ast.unparse(node)!r}: expected a comparison (<, <=, >, >=)")


def _expr(node, sizes, consts, signals) -> tuple[Expr, int]:
    if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
        value = np.array([float(node.value)])
        return (lambda env: value), 1
    if isinstance(node, ast.Name):
        if node.id not in consts:
            known = ", ".join(consts) or "none"
            raise ConditionError(f"unknown constant {node.id!r} (constants: {known})")
        value = consts[node.id]
        return (lambda env: value), value.size
    if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
        ref = (node.value.id, node.attr)
        if ref not in sizes:
            raise ConditionError(f"unknown signal {node.value.id}.{node.attr}")
        if ref not in signals:
            signals.append(ref)
        name = input_name(*ref)
        return (lambda env: env[name]), sizes[ref]
    if isinstance(node, ast.Subscript):
        inner, size = _expr(node.value, sizes, consts, signals)
        index = _index(node.slice, size, ast.unparse(node))
        width = len(range(size)[index]) if isinstance(index, slice) else 1
        return (lambda env: np.atleast_1d(inner(env)[index])), width
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        inner, size = _expr(node.operand, sizes, consts, signals)
        return (lambda env: -inner(env)), size
    if isinstance(node, ast.BinOp) and type(node.op) in _BIN:
        a, sa = _expr(node.left, sizes, consts, signals)
        b, sb = _expr(node.right, sizes, consts, signals)
        if sa != sb and 1 not in (sa, sb):
            raise ConditionError(f"{ast.unparse(node)!r}: sizes {sa} and {sb} do not match")
        op = _BIN[type(node.op)]
        return (lambda env: op(a(env), b(env))), max(sa, sb)
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and len(node.args) == 1:
        fn = _FUNCS.get(node.func.id)
        if fn is None:
            raise ConditionError(f"unknown function {node.func.id!r} (known: {', '.join(_FUNCS)})")
        arg, size = _expr(node.args[0], sizes, consts, signals)
        return (lambda env: fn(arg(env))), (size if node.func.id in ("abs", "wrap") else 1)
    raise ConditionError(f"{ast.unparse(node)!r} is not allowed in a condition")


def _index(node, size: int, text: str) -> int | slice:
    def whole(n) -> int | None:
        if n is None:
            return None
        if isinstance(n, ast.Constant) and isinstance(n.value, int):
            return n.value
        raise ConditionError(f"{text!r}: indices must be integer numbers")

    if isinstance(node, ast.Slice):
        sl = slice(whole(node.lower), whole(node.upper))
        if not range(size)[sl]:
            raise ConditionError(f"{text!r}: empty slice of a vector of size {size}")
        return sl
    i = whole(node)
    if i is None or not -size <= i < size:
        raise ConditionError(f"{text!r}: index out of range for size {size} (0-based)")
    return i


Action = tuple[str, dict, str]  # (event, its `set`, its key path)


def add_events(system: SystemStructure, s: Scenario, problems: Problems) -> list[Action]:
    """One EventUnit per event, connected to the signals its condition reads. Returns the
    `action: set` events, for add_event_actions once every connection is known."""
    actions: list[Action] = []
    sizes = {(u, p.name): p.size for u, e in system.units.items() for p in e.description.outputs}
    for name, raw in (s.events or {}).items():
        where = f"events.{name}"
        cfg = convert(EventConfig, raw, where, problems)
        if cfg is None:
            continue
        if name in system.units or name in s.units:
            problems.add(where, f"an event cannot share the name of unit {name!r}")
            continue
        if cfg.when is None and cfg.at is None:
            problems.add(where, "an event needs `when:` (a condition) or `at:` (a time)")
            continue
        words = [k for k, v in cfg.constants.items() if v and isinstance(v[0], bool | str)]
        for k in words:
            problems.add(f"{where}.constants.{k}", "expected a number or a list of numbers")
        if words:
            continue
        consts = {k: np.asarray(v, float) for k, v in cfg.constants.items() if v is not None}
        cond = None
        if cfg.when is not None:
            try:
                cond = compile_condition(cfg.when, sizes, consts)
            except ConditionError as e:
                problems.add(f"{where}.when", str(e))
                continue
        period = cfg.period if cfg.period is not None else s.time.step
        if period <= 0:
            problems.add(f"{where}.period", "must be > 0")
            continue
        if cfg.action not in ACTIONS:
            problems.add(f"{where}.action", f"expected one of {', '.join(ACTIONS[1:])}")
            continue
        if (cfg.action == "set") != bool(cfg.set):
            key, text = ("set", "action set needs `set: {unit.name: value}`")
            if cfg.set:
                key, text = ("action", "`set` is only carried out with `action: set`")
            problems.add(f"{where}.{key}", text)
            continue
        if cfg.set:
            actions.append((name, dict(cfg.set), where))
        reads = {ref: sizes[ref] for ref in (cond.signals if cond else [])}
        unit = EventUnit(name, cond, cfg.at, reads, stop=cfg.action == "stop")
        system.add(unit, period)
        sizes.update({(name, "raised"): 1, (name, "at"): 1})  # later events may read this one
        for src, port in cond.signals if cond else []:
            system.connections.append(Connection(src, port, name, input_name(src, port)))
    return actions


def add_event_actions(system: SystemStructure, actions: list[Action], problems: Problems) -> None:
    """Wrap every unit an `action: set` event changes (module docstring); after the
    connections, so that a connected input can be refused."""
    for event, sets, where in actions:
        changes: dict[str, tuple[dict, dict]] = {}
        for key, value in sets.items():
            path = f"{where}.set.{key}"
            found = _target(system, key, value)
            if isinstance(found, str):
                problems.add(path, found)
                continue
            unit, kind, name, array = found
            parameters, inputs = changes.setdefault(unit, ({}, {}))
            (inputs if kind == "input" else parameters)[name] = array
        for unit, (parameters, inputs) in changes.items():
            entry = system.units[unit]
            wrapped = SetOnEvent(entry.unit, event, parameters, inputs)
            desc = wrapped.describe()
            system.units[unit] = dataclasses.replace(entry, unit=wrapped, description=desc)
            system.connections.append(Connection(event, "raised", unit, wrapped.port))


def _target(system: SystemStructure, key: str, value) -> tuple | str:
    """(unit, 'parameter' | 'input', name, value array) for `unit.name`, or what is wrong."""
    unit, dot, name = key.partition(".")
    entry = system.units.get(unit)
    if not dot or entry is None:
        known = ", ".join(n for n, e in system.units.items() if e.description.kind != "event")
        return f"expected unit.parameter or unit.input of a unit (units: {known})"
    d = entry.description
    params, inputs = [p.name for p in d.parameters], [p.name for p in d.inputs]
    if name in params:
        port, kind = d.parameter(name), "parameter"
        if not entry.unit.tunable:
            return (
                f"unit {unit!r} ({d.kind}) cannot change its parameters while running; "
                f"set an unconnected input instead (inputs: {', '.join(inputs) or 'none'})"
            )
    elif name in inputs:
        port, kind = d.input(name), "input"
        src = next((c for c in system.connections if c.dst == unit and c.dst_port == name), None)
        if src is not None:
            return (
                f"input {key} is connected (from {src.src}.{src.src_port}), which sets it at "
                "every step: set a parameter or an unconnected input"
            )
    else:
        return (
            f"unit {unit!r} has no parameter or input {name!r} (parameters: "
            f"{', '.join(params) or 'none'}; inputs: {', '.join(inputs) or 'none'})"
        )
    try:
        return unit, kind, name, port.coerce(list(value))
    except ValueError as e:
        return f"{kind} {key}: {e}"


def event_signals(system: SystemStructure, recorded: list[tuple[str, str]]) -> list:
    """The events' outputs not yet recorded: events always go into the CSV."""
    out = []
    for name, entry in system.units.items():
        if entry.description.kind == "event":
            out += [(name, p) for p in ("raised", "at") if (name, p) not in recorded]
    return out
