"""Step order within one instant: Gauss-Seidel along the connection graph.

Feedthrough units (outputs at t computed from inputs at t) must step after the feedthrough
units they read from, so they are sorted topologically along non-delayed connections; a cycle
among them is an algebraic loop and an error that names its units. Units without feedthrough
(plants) read their inputs at t and produce values at t + dt, so they step last and break loops;
so does a connection from a state port of a feedthrough unit (`UnitDescription.state_outputs`).
"""

from __future__ import annotations

from cosim.errors import WiringError
from cosim.system import SystemStructure


class AlgebraicLoopError(WiringError, ValueError):
    """A cycle of non-delayed connections between feedthrough units."""

    def __init__(self, loop: list[str]):
        self.loop = loop
        path = " -> ".join(loop + loop[:1])
        super().__init__(
            f"algebraic loop without delay: {path}; break it with a unit without "
            "feedthrough or declare one connection with `delay: true`"
        )


def step_order(system: SystemStructure) -> list[str]:
    """Unit names in the order they step at a common instant (stable: scenario order)."""
    names = list(system.units)
    feed = [n for n in names if system.units[n].description.feedthrough]
    deps: dict[str, list[str]] = {n: [] for n in feed}
    for c in system.connections:
        if system.units[c.src].description.is_state_output(c.src_port):
            continue  # a state port's value at t is known before its unit steps at t
        if not c.delay and c.src in deps and c.dst in deps and c.src != c.dst:
            if c.src not in deps[c.dst]:
                deps[c.dst].append(c.src)
        elif not c.delay and c.src == c.dst and c.src in deps:
            raise AlgebraicLoopError([c.src])
    order: list[str] = []
    state: dict[str, int] = {}  # 1 = on the stack, 2 = done

    def visit(n: str, stack: list[str]) -> None:
        if state.get(n) == 2:
            return
        if state.get(n) == 1:
            raise AlgebraicLoopError(stack[stack.index(n) :])
        state[n] = 1
        stack.append(n)
        for d in deps[n]:
            visit(d, stack)
        stack.pop()
        state[n] = 2
        order.append(n)

    for n in feed:
        visit(n, [])
    return order + [n for n in names if n not in deps]
