"""One partition's system, cut out of the whole: local units, proxies for the others.

Every partition builds the WHOLE system from the scenario, then keeps:

- its own units, the ones read elsewhere wrapped in a ServedUnit;
- a ProxyUnit for every other unit, with only the outputs read here (often none);
- the connections into its own units.

Units are inserted in the global step order. The step order of the cut system is then the
global one (a topological sort of a graph whose insertion order is already topological returns
that order; checked, not assumed), every partition visits the same instants as one process,
and each proxy sits where the real unit sits. That is why a feedthrough crossing (camera at t
-> controller at t on the other computer) arrives in the right order: the partition waits at
the proxy exactly where one process would have computed the value, and no one ever waits for
a value that comes later in the global order, so there is no deadlock and no change to the
scheduler.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json

from cosim.algorithms.ordering import step_order
from cosim.errors import LinkError
from cosim.links.exchange import Crossing, Exchange
from cosim.scenario.apply import Plan
from cosim.scenario.partitions import Layout
from cosim.system import SystemStructure
from cosim.units.remote import STOP_PORT, ProxyUnit, ServedUnit


def crossings(system: SystemStructure, owner: dict[str, str]) -> list[Crossing]:
    """Every unit with an output read in another partition: ports and reading partitions.

    A unit that may ask the run to stop (`may_stop`: an event with `action: stop`, an FMU
    that may terminate) is read by every partition through its stop channel (STOP_PORT,
    after its real ports): each must end at the instant the unit asked, at its place in the
    step order, as one process does; its proxy there raises the stop (cosim.units.remote)."""
    found: dict[str, Crossing] = {}
    parts = list(dict.fromkeys(owner.values()))
    for name, entry in system.units.items():
        if entry.description.may_stop:
            others = [p for p in parts if p != owner[name]]
            if others:
                found[name] = Crossing(name, owner[name], [], others)
    for c in system.connections:
        src_part, dst_part = owner[c.src], owner[c.dst]
        if src_part == dst_part:
            continue
        x = found.setdefault(c.src, Crossing(c.src, src_part, [], []))
        if dst_part not in x.readers:
            x.readers.append(dst_part)
        if all(p != c.src_port for p, _ in x.ports):
            x.ports.append((c.src_port, system.units[c.src].description.output(c.src_port).size))
    for x in found.values():  # ports in the unit's own order: the same on both sides
        order = [p.name for p in system.units[x.unit].description.outputs]
        x.ports.sort(key=lambda p: order.index(p[0]))
        if system.units[x.unit].description.may_stop:
            x.ports.append(STOP_PORT)
    return list(found.values())


def cut(system: SystemStructure, layout: Layout, part: str, exchange: Exchange) -> SystemStructure:
    """The system partition `part` runs (see the module docstring)."""
    owner = layout.owner
    order = step_order(system)
    served = exchange.served
    local = SystemStructure()
    for name in order:
        entry = system.units[name]
        if owner[name] == part:
            unit = entry.unit
            if name in served:
                unit = ServedUnit(unit, served[name].ports, exchange)
            local.add(
                unit,
                entry.period_ns,
                parameters=entry.parameters,
                initial_inputs=entry.initial_inputs,
            )
        else:
            wanted = exchange.wanted.get(name)
            ports = wanted.ports if wanted else []
            proxy = ProxyUnit(name, entry.description, owner[name], ports, exchange)
            local.add(proxy, entry.period_ns)
    local.connections = [c for c in system.connections if owner[c.dst] == part]
    if step_order(local) != order:
        raise LinkError(f"partition {part}: its step order differs from the whole system's")
    return local


def partition_plan(plan: Plan, layout: Layout, part: str, exchange: Exchange) -> Plan:
    """The Plan of one partition: its system and its own recorded signals, no analysis (the
    metrics and plots are computed once, on the merged results)."""
    owner = layout.owner
    scenario = dataclasses.replace(plan.scenario, metrics={}, plots={}, compare=None)
    return dataclasses.replace(
        plan,
        scenario=scenario,
        system=cut(plan.system, layout, part, exchange),
        record=[(u, p) for u, p in plan.record if owner[u] == part],
        variants={},
    )


def digest(plan: Plan, stop_ns: int) -> str:
    """A fingerprint of what a partition runs: the resolved scenario, the step order, periods
    and the stop time. Peers compare it before the first step."""
    system = plan.system
    text = json.dumps(
        {
            "scenario": plan.data,
            "order": step_order(system),
            "periods": {n: e.period_ns for n, e in system.units.items()},
            "stop": stop_ns,
        },
        sort_keys=True,
        default=str,
    )
    return hashlib.sha256(text.encode()).hexdigest()[:16]
