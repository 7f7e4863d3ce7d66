"""The system structure as data: which units, at which periods, connected how.

Kept apart from the scenario file (cosim.scenario) and from stepping (cosim.execution), as in
libcosim's `system_structure`: one structure serves many runs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from cosim.errors import PortError, WiringError
from cosim.unit import Unit, UnitDescription


@dataclass(frozen=True)
class Connection:
    """`src.src_port -> dst.dst_port`. `delay` reads the source's value from before the
    current instant (breaks an algebraic loop between feedthrough units on purpose)."""

    src: str
    src_port: str
    dst: str
    dst_port: str
    delay: bool = False

    def __str__(self) -> str:
        arrow = "-(delay)->" if self.delay else "->"
        return f"{self.src}.{self.src_port} {arrow} {self.dst}.{self.dst_port}"


@dataclass
class UnitEntry:
    """One unit in the system: the unit, its description, its period and its start values."""

    unit: Unit
    period_ns: int
    description: UnitDescription
    parameters: dict = field(default_factory=dict)
    initial_inputs: dict = field(default_factory=dict)


@dataclass
class SystemStructure:
    """Units by name (insertion order is the tie-break of the step order) and connections."""

    units: dict[str, UnitEntry] = field(default_factory=dict)
    connections: list[Connection] = field(default_factory=list)

    def add(self, unit: Unit, period_ns: int, **kwargs) -> UnitEntry:
        if unit.name in self.units:
            raise WiringError(f"duplicate unit name {unit.name!r}")
        if period_ns <= 0:
            raise WiringError(f"unit {unit.name!r}: period must be > 0")
        entry = UnitEntry(unit, period_ns, unit.describe(), **kwargs)
        self.units[unit.name] = entry
        return entry

    def connect(self, src: str, src_port: str, dst: str, dst_port: str, delay: bool = False):
        """Add a connection after checking names and sizes (WiringError says what is wrong)."""
        conn = Connection(src, src_port, dst, dst_port, delay)
        problems = check_connection(self, conn)
        if problems:
            raise WiringError("; ".join(problems))
        self.connections.append(conn)
        return conn


def check_connection(system: SystemStructure, conn: Connection) -> list[str]:
    """Everything wrong with one connection, as messages (empty list: fine)."""
    problems = []
    src = system.units.get(conn.src)
    dst = system.units.get(conn.dst)
    if src is None:
        problems.append(f"unknown unit {conn.src!r} (known: {', '.join(system.units)})")
    if dst is None:
        problems.append(f"unknown unit {conn.dst!r} (known: {', '.join(system.units)})")
    if problems or src is None or dst is None:
        return problems
    try:
        out = src.description.output(conn.src_port)
    except PortError as e:
        problems.append(f"unit {conn.src!r}: {e.args[0]}")
    try:
        inp = dst.description.input(conn.dst_port)
    except PortError as e:
        problems.append(f"unit {conn.dst!r}: {e.args[0]}")
    if not problems and out.size != inp.size:
        problems.append(
            f"size mismatch: {conn.src}.{conn.src_port} has {out.size} values, "
            f"{conn.dst}.{conn.dst_port} expects {inp.size}"
        )
    return problems
