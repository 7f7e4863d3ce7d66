"""The master: owns the units and the integer timeline, steps every unit at its own period.

Multi-rate and deterministic: each unit steps at start + k * period (integer nanoseconds). At an
instant, the units due step in `step_order` (Gauss-Seidel). Inputs are sample-and-hold: a unit
reads, for each connected input, the source's value valid at that instant:

- a feedthrough source that stepped at t0 <= t holds the value computed at t0;
- a source without feedthrough that already advanced past t (its step crossed t) provides its
  previous value, the one at its last time <= t (never a value from the future);
- a `delay` connection from a feedthrough source reads the value from before the instant.

Observers (recorders, progress) see every instant after the units stepped. A unit that raises
stops the run: every unit's `end()` is called, observers are closed (what was written stays
readable), and a UnitError names the unit, the time and the cause.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from cosim.algorithms.ordering import step_order
from cosim.errors import UnitError
from cosim.system import SystemStructure, UnitEntry
from cosim.time import to_s


class Observer(Protocol):
    """Reads the system at instants; never writes. Lifecycle: start -> observe* -> finish."""

    def start(self, execution: Execution) -> None: ...

    def observe(self, t_ns: int, execution: Execution) -> None: ...

    def finish(self, execution: Execution, error: BaseException | None) -> None: ...


@dataclass
class _Slot:
    """Run-time bookkeeping of one unit: held outputs with the time they are valid at."""

    name: str
    entry: UnitEntry
    next_ns: int
    outputs: dict[str, np.ndarray] = field(default_factory=dict)
    out_time: int = 0
    prev_outputs: dict[str, np.ndarray] = field(default_factory=dict)
    sources: list[tuple[str, _Slot, str, bool]] = field(default_factory=list)
    steps: int = 0
    feedthrough: bool = True
    period_ns: int = 0

    def value(self, port: str, t_ns: int, delayed: bool) -> np.ndarray:
        if self.out_time > t_ns:  # stepped past t (no feedthrough): its value at t is the last
            return self.prev_outputs[port]
        if delayed and self.feedthrough and self.out_time == t_ns and self.steps:
            return self.prev_outputs[port]
        return self.outputs[port]


class Execution:
    """Runs a SystemStructure from start to stop. Single use: build, `run()`, read results."""

    def __init__(
        self,
        system: SystemStructure,
        start_ns: int,
        stop_ns: int,
        observers: Sequence[Observer] = (),
        on_instant: Callable[[int], None] | None = None,
    ):
        if stop_ns <= start_ns:
            raise ValueError("stop time must be after start time")
        self.system = system
        self.start_ns = start_ns
        self.stop_ns = stop_ns
        self.observers = list(observers)
        self.on_instant = on_instant
        self.order = step_order(system)
        self.now_ns = start_ns
        self._slots = {
            n: _Slot(n, e, start_ns, feedthrough=e.description.feedthrough, period_ns=e.period_ns)
            for n in self.order
            for e in (system.units[n],)
        }
        for c in system.connections:
            self._slots[c.dst].sources.append((c.dst_port, self._slots[c.src], c.src_port, c.delay))

    # -- reading (observers) -------------------------------------------------------------
    def value(self, unit: str, port: str) -> np.ndarray:
        """The value of an output valid at the current instant."""
        return self._slots[unit].value(port, self.now_ns, False)

    def step_counts(self) -> dict[str, int]:
        return {n: s.steps for n, s in self._slots.items()}

    # -- running -------------------------------------------------------------------------
    def run(self) -> None:
        """Initialise every unit, step to the stop time, end every unit (also on failure)."""
        started: list[_Slot] = []
        error: BaseException | None = None
        try:
            for slot in self._slots.values():
                started.append(slot)
                self._guard(slot, self.start_ns, self._initialize, slot)
            for obs in self.observers:
                obs.start(self)
            self._loop()
        except BaseException as e:  # KeyboardInterrupt too: observers must close cleanly
            error = e
            raise
        finally:
            for slot in started:
                try:
                    slot.entry.unit.end()
                except Exception:  # end() must not raise; never mask the first error
                    pass
            for obs in self.observers:
                obs.finish(self, error)

    def _initialize(self, slot: _Slot) -> None:
        entry = slot.entry
        entry.unit.setup(entry.parameters, self.start_ns)
        if entry.initial_inputs:
            entry.unit.set_inputs(entry.initial_inputs)
        entry.unit.start()
        slot.outputs = entry.unit.get_outputs()
        slot.prev_outputs = slot.outputs
        slot.out_time = self.start_ns

    def _loop(self) -> None:
        slots = [self._slots[n] for n in self.order]
        observers = self.observers
        t = self.start_ns
        slot = slots[0]
        try:
            while t < self.stop_ns:
                self.now_ns = t
                for slot in slots:
                    if slot.next_ns == t:
                        self._step(slot, t)
                for obs in observers:
                    obs.observe(t, self)
                if self.on_instant is not None:
                    self.on_instant(t)
                t = min([s.next_ns for s in slots])
        except UnitError:
            raise
        except Exception as e:  # the unit that was stepping at t failed
            raise UnitError(slot.name, to_s(t), f"{type(e).__name__}: {e}") from e
        self.now_ns = self.stop_ns
        for obs in observers:
            obs.observe(self.stop_ns, self)

    def _step(self, slot: _Slot, t: int) -> None:
        unit = slot.entry.unit
        if slot.sources:
            values = {}
            for dst, src, port, delayed in slot.sources:
                if src.out_time > t or (delayed and src.out_time == t and src.feedthrough):
                    values[dst] = src.prev_outputs[port]
                else:
                    values[dst] = src.outputs[port]
            unit.set_inputs(values)
        dt = slot.period_ns
        unit.do_step(t, dt)
        slot.prev_outputs = slot.outputs
        slot.outputs = unit.get_outputs()
        slot.out_time = t if slot.feedthrough else t + dt
        slot.steps += 1
        slot.next_ns = t + dt

    def _guard(self, slot: _Slot, t: int, fn: Callable, *args) -> None:
        try:
            fn(*args)
        except UnitError:
            raise
        except Exception as e:
            raise UnitError(slot.name, to_s(t), f"{type(e).__name__}: {e}") from e

    def fail(self, unit: str, cause: str) -> None:
        """Observers call this to stop the run on a unit's behalf (e.g. a non-finite output)."""
        raise UnitError(unit, to_s(self.now_ns), cause)
