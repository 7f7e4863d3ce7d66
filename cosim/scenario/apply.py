"""Turn a checked Scenario into wiring: units, connections, recording, metrics and plots.

Every problem (unknown kind/unit/port/parameter, size mismatch, loop without delay, missing FMU,
unrecorded metric signal) is collected with its key path; one ScenarioError lists them all.
Nothing is instantiated or run here: units are constructed and described only.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim.algorithms.ordering import AlgebraicLoopError, step_order
from cosim.analysis_specs import check_spec
from cosim.errors import PortError, ScenarioError
from cosim.portnames import selection, selection_text
from cosim.scenario.events import add_event_actions, add_events, event_signals
from cosim.scenario.files import PathPolicy
from cosim.scenario.loader import load_scenario
from cosim.scenario.partitions import check_partitions, crossing_loops, owners
from cosim.scenario.preflight import build_unit
from cosim.scenario.schema import ConnectionConfig, Scenario, UnitConfig
from cosim.scenario.strict import Problems
from cosim.system import Connection, SystemStructure, check_connection, overlap
from cosim.time import to_s


@dataclass
class Plan:
    """Everything a run needs, resolved and checked."""

    scenario: Scenario
    file: Path
    data: dict  # the merged scenario mapping (for the manifest)
    system: SystemStructure
    record: list[tuple[str, str]] = field(default_factory=list)
    record_period_ns: int = 0
    variants: dict[str, Plan] = field(default_factory=dict)  # compare: name -> plan
    paths: PathPolicy | None = None  # where its files may be (variants are held to it too)


def plan_scenario(path: str | Path, allow_paths: Sequence[str | Path] = ()) -> Plan:
    """Load, check and wire a scenario file; raise ScenarioError with every problem found.

    A scenario with a `compare:` section is checked with every variant applied too, so a bad
    variant is reported before anything runs (see cosim.compare). Files it reads must lie in
    its folder tree or in `allow_paths` (cosim.scenario.files)."""
    path = Path(path)
    scenario, data, problems = load_scenario(path, allow_paths)
    if problems:  # schema problems first: wiring a half-parsed file would only add noise
        raise ScenarioError(problems)
    plan = wire(scenario, data, path, problems)
    if scenario.compare is not None:
        from cosim.scenario.variants import plan_variants

        plan.variants = plan_variants(plan, wire)
    return plan


def wire(scenario: Scenario, data: dict, path: Path, problems: Problems) -> Plan:
    """Units, connections and recording of a schema-checked scenario (ScenarioError if wrong)."""
    system = SystemStructure()
    _check_time(scenario, problems)
    for name, cfg in scenario.units.items():
        _add_unit(system, name, cfg, scenario, path.parent, problems)
        if name not in system.units:  # its problem is reported; do not repeat it per reference
            problems.broken_units.add(name)
    actions = add_events(system, scenario, problems)
    for i, item in enumerate(scenario.connections):
        _connect(system, item, f"connections[{i}]", problems)
    add_event_actions(system, actions, problems)
    try:
        step_order(system)
    except AlgebraicLoopError as e:
        across = crossing_loops(system, e.loop, owners(scenario))
        problems.add("partitions" if across else "connections", across or str(e))
    check_partitions(scenario, system, path.parent, problems)
    plan = Plan(scenario, path, data, system, paths=problems.paths)
    plan.record_period_ns = scenario.record.period or scenario.time.step
    plan.record = _record_signals(scenario, system, problems)
    plan.record += event_signals(system, plan.record)
    if problems:
        raise ScenarioError(problems)
    return plan


def _check_time(s: Scenario, problems: Problems) -> None:
    if s.time.stop <= s.time.start:
        problems.add("time.stop", "must be after time.start")
    if s.time.step <= 0:
        problems.add("time.step", "must be > 0")
    if s.record.period is not None and s.record.period <= 0:
        problems.add("record.period", "must be > 0")
    if not s.units:
        problems.add("units", "a scenario needs at least one unit")


def _add_unit(
    system: SystemStructure, name: str, cfg: UnitConfig, s: Scenario, base: Path, problems
) -> None:
    where = f"units.{name}"
    if not name.isidentifier():
        problems.add(where, "unit names must be identifiers (letters, digits, _)")
        return
    period = cfg.period if cfg.period is not None else s.time.step
    if period <= 0:
        problems.add(f"{where}.period", "must be > 0")
        return
    try:
        unit = build_unit(name, cfg, base, to_s(period), problems)
        if unit is None:
            return
        desc = unit.describe()
    except ImportError as e:
        problems.add(f"{where}.kind", f"kind {cfg.kind!r} is not available here: {e}")
        return
    except (ValueError, TypeError, OSError) as e:
        problems.add(f"{where}.options", str(e))
        return
    except Exception as e:  # noqa: BLE001 - a bad option must not end validation in a traceback
        problems.add(f"{where}.options", f"cannot build the unit: {type(e).__name__}: {e}")
        return
    params = _values(cfg.parameters, desc.parameters, f"{where}.parameters", "parameter", problems,
                     desc.unsettable)  # fmt: skip
    inputs = _values(cfg.inputs, desc.inputs, f"{where}.inputs", "input", problems)
    check = getattr(unit, "parameter_problems", None)  # a kind's own ranges (omega0 > 0, ...)
    for key, message in (check(params) if check else {}).items():
        problems.add(f"{where}.parameters.{key}", message)
    if any(p.name == "seed" for p in desc.parameters) and "seed" not in params:
        params["seed"] = np.array([float(derived_seed(s.seed, name))])
    system.add(unit, period, parameters=params, initial_inputs=inputs)


def derived_seed(seed: int, unit: str) -> int:
    """A unit's seed from the scenario seed and its name: stable across runs and processes."""
    return zlib.crc32(f"{seed}:{unit}".encode()) & 0x7FFFFFFF


def _values(given: dict, ports, where: str, what: str, problems: Problems, rules=None) -> dict:
    """Given values checked against the ports (name, size, exact fit in the port's dtype);
    `rules` names what exists but cannot be set, with the reason (an FMU's calculated
    variables)."""
    out = {}
    by_name = {p.name: p for p in ports}
    for key, value in given.items():
        port = by_name.get(key)
        if port is None:
            if rules and key in rules:
                problems.add(f"{where}.{key}", f"{key!r} cannot be set: {rules[key]}")
                continue
            known = ", ".join(by_name) or "none"
            problems.add(f"{where}.{key}", f"unknown {what} {key!r}; known: {known}")
            continue
        try:
            out[key] = port.coerce(list(value))
        except ValueError as e:
            problems.add(f"{where}.{key}", str(e))
    return out


def parse_endpoint(text: str) -> tuple[str, str]:
    """'unit.port' -> ('unit', 'port'); ValueError if it is not of that shape."""
    unit, dot, port = text.strip().partition(".")
    if not dot or not unit or not port:
        raise ValueError(f"expected 'unit.port', got {text!r}")
    return unit, port


def _connect(system: SystemStructure, item, where: str, problems: Problems) -> None:
    if isinstance(item, str):
        src_text, arrow, dst_text = item.partition("->")
        if not arrow:
            problems.add(where, f"expected 'unit.port -> unit.port', got {item!r}")
            return
        item = ConnectionConfig(src=src_text, dst=dst_text)
    try:
        src, sp = parse_endpoint(item.src)
        dst, dp = parse_endpoint(item.dst)
        sp, src_el = selection(sp)
        dp, dst_el = selection(dp)
    except ValueError as e:
        problems.add(where, str(e))
        return
    if {src, dst} & problems.broken_units:
        return
    conn = Connection(src, sp, dst, dp, item.delay, src_el, dst_el)
    found = check_connection(system, conn)
    for message in found:
        problems.add(where, message)
    if not found:
        if any(overlap(c, conn) for c in system.connections):
            target = selection_text(dp, dst_el)
            problems.add(where, f"input {dst}.{target} is already connected")
            return
        system.connections.append(conn)


def _dtype(system: SystemStructure, ref: tuple[str, str]) -> str:
    return system.units[ref[0]].description.output(ref[1]).dtype


def _text(system: SystemStructure, ref: tuple[str, str]) -> bool:
    """A text or bytes port (FMI String, Binary): the CSV records it, .npy and analyses not."""
    return _dtype(system, ref) in ("str", "bytes")


def _record_signals(s: Scenario, system: SystemStructure, problems: Problems) -> list:
    npy = s.record.format == "npy"
    if s.record.signals is None:
        chosen = [(u, p.name) for u, e in system.units.items() for p in e.description.outputs]
        texts = [f"{u}.{p}" for u, p in chosen if _text(system, (u, p))]
        if npy and texts:
            problems.add(
                "record.format",
                f"npy cannot hold text or bytes ports ({', '.join(texts)}: FMI String/Binary); "
                "record them as csv, or list the signals to record in record.signals",
            )
    else:
        chosen = []
        for i, text in enumerate(s.record.signals):
            ref = _signal(system, text, f"record.signals[{i}]", problems)
            if ref and npy and _text(system, ref):
                problems.add(
                    f"record.signals[{i}]",
                    f"{text} carries {_dtype(system, ref)} values (FMI String/Binary); "
                    "record.format npy holds numbers and bools only: use csv",
                )
            elif ref and ref not in chosen:
                chosen.append(ref)
    needed: list[tuple[str, str]] = []
    outputs = [(u, p) for u, e in system.units.items() for p in e.description.outputs]
    sizes = {f"{u}.{p.name}": p.size for u, p in outputs}
    for section, specs in (("metrics", s.metrics), ("plots", s.plots)):
        for name, spec in specs.items():
            refs = [
                _signal(system, text, f"{section}.{name}.{key}", problems)
                for key, text in spec.references()
            ]
            for (key, text), ref in zip(spec.references(), refs, strict=True):
                if ref and _text(system, ref):
                    problems.add(
                        f"{section}.{name}.{key}",
                        f"{text} carries {_dtype(system, ref)} values; {section} need numbers",
                    )
            needed += [r for r in refs if r and not _text(system, r)]
            if all(refs):  # its settings, by the check the analysis runs
                for key, message in check_spec(spec, sizes):
                    problems.add(f"{section}.{name}.{key}", message)
    return chosen + [r for r in dict.fromkeys(needed) if r not in chosen]


def _signal(system: SystemStructure, text: str, where: str, problems: Problems):
    try:
        unit, port = parse_endpoint(text)
    except ValueError as e:
        problems.add(where, str(e))
        return None
    entry = system.units.get(unit)
    if entry is None and unit in problems.broken_units:
        return None
    if entry is None:
        problems.add(where, f"unknown unit {unit!r} (known: {', '.join(system.units)})")
        return None
    try:
        entry.description.output(port)
    except PortError as e:
        problems.add(where, f"unit {unit!r}: {e.args[0]}")
        return None
    return (unit, port)
