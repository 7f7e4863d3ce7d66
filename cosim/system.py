"""The system structure as data: which units, at which periods, connected how.

Kept apart from the scenario file (cosim.scenario) and from stepping (cosim.execution), as in
libcosim's `system_structure`: one structure serves many runs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from cosim.errors import PortError, WiringError
from cosim.portnames import selection_text
from cosim.unit import Unit, UnitDescription


@dataclass(frozen=True)
class Connection:
    """`src.src_port -> dst.dst_port`. `delay` reads the source's value from before the
    current instant (breaks an algebraic loop between feedthrough units on purpose).
    `src_elements` / `dst_elements` select elements of a port (0-based indices; None: the
    whole port; cosim.portnames.selection parses `y[1:3]`); the sizes must agree, and an input
    fed element-wise keeps its initial value in the elements nothing feeds."""

    src: str
    src_port: str
    dst: str
    dst_port: str
    delay: bool = False
    src_elements: tuple[int, ...] | None = None
    dst_elements: tuple[int, ...] | None = None

    def __str__(self) -> str:
        arrow = "-(delay)->" if self.delay else "->"
        src = selection_text(self.src_port, self.src_elements)
        dst = selection_text(self.dst_port, self.dst_elements)
        return f"{self.src}.{src} {arrow} {self.dst}.{dst}"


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

    def connect(
        self,
        src: str,
        src_port: str,
        dst: str,
        dst_port: str,
        delay: bool = False,
        src_elements: tuple[int, ...] | None = None,
        dst_elements: tuple[int, ...] | None = None,
    ):
        """Add a connection after checking names and sizes (WiringError says what is wrong)."""
        conn = Connection(src, src_port, dst, dst_port, delay, src_elements, dst_elements)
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
    if problems:
        return problems
    for port, elements, end in (
        (out, conn.src_elements, conn.src),
        (inp, conn.dst_elements, conn.dst),
    ):
        if elements is not None and elements[-1] >= port.size:
            problems.append(
                f"{end}.{selection_text(port.name, elements)}: {port.name} has {port.size} "
                f"element{'s' if port.size > 1 else ''} (1 .. {port.size})"
            )
    if problems:
        return problems
    text = {"str": "text (FMI String)", "bytes": "bytes (FMI Binary)"}
    if (out.dtype in text or inp.dtype in text) and out.dtype != inp.dtype:
        problems.append(
            f"type mismatch: {conn.src}.{conn.src_port} carries {out.dtype}, "
            f"{conn.dst}.{conn.dst_port} expects {inp.dtype}: "
            f"{text.get(out.dtype) or text[inp.dtype]} connects only to its own type"
        )
        return problems
    n_out = out.size if conn.src_elements is None else len(conn.src_elements)
    n_in = inp.size if conn.dst_elements is None else len(conn.dst_elements)
    if n_out != n_in:
        problems.append(
            f"size mismatch: {conn.src}.{selection_text(conn.src_port, conn.src_elements)} has "
            f"{n_out} values, {conn.dst}.{selection_text(conn.dst_port, conn.dst_elements)} "
            f"expects {n_in}"
        )
    return problems


def overlap(a: Connection, b: Connection) -> bool:
    """True when the two connections feed a common element of one input."""
    if (a.dst, a.dst_port) != (b.dst, b.dst_port):
        return False
    if a.dst_elements is None or b.dst_elements is None:
        return True
    return bool(set(a.dst_elements) & set(b.dst_elements))
