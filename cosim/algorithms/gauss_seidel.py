"""Multi-rate Gauss-Seidel: every unit at its own period, in dependency order at an instant.

Each unit steps at start + k * period (integer nanoseconds). At an instant, the units due step
in `step_order` (feedthrough units topologically, then units without feedthrough). Inputs are
sample-and-hold; the one read rule (`_Slot.read`) gives, for an output port at instant t
(output timing is per port: `UnitDescription.is_state_output`):

- a feedthrough port whose unit stepped at t0 <= t: the value computed at t0;
- a state port (no feedthrough) whose unit already advanced past t (its step crossed t): its
  previous value, the one at its last time <= t (never a value from the future);
- through a `delay` connection, a feedthrough port whose unit stepped AT t: its value from
  before t.

Initialisation propagates initial values in dependency order before the first step (libcosim
does so before `start_simulation`): units without feedthrough report their initial outputs
after setup (their state: valid at the start by definition) and every reader gets them; then
feedthrough units get their connected inputs and start, in topological order, and pass their
outputs (valid at the start time once started: the exported FMUs compute them in
initialisation mode) on to their readers; units without feedthrough start last, with every
connected input at its start-time value, so a plant's initial acceleration comes from the
command valid at the start. A source that has not started when a reader does (a `delay` back
up the order) leaves the start value.

An early stop (a unit raising cosim.unit.StopRequested from do_step at t) makes t the stop
instant: the requester's outputs are read as after any step, the units still due at t step as
at a stop (feedthrough only), `stop_request` says who, when and why, and nothing steps again.

At the stop instant only feedthrough units due then step (their values AT the stop). A unit
without feedthrough never steps past the stop: when its period does not divide the run, its
last step is shortened to end at the stop; a unit that declares `fixed_step` cannot, and such
a run is refused before it starts (`check_stop`).

FMU units with Float64 ports only, consecutive in the order at one period, are stepped by
the native kernel (cosim.algorithms.native_runs, cosim.units.fmu_kernel): the same FMI calls
on the same values, so the same results bit for bit, without the Python per call.
`GaussSeidel(native=False)` (or AFP_COSIM_FMU_KERNEL=0) steps every unit from Python.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np

from cosim.algorithms import native_runs
from cosim.algorithms.base import Algorithm
from cosim.algorithms.elements import Gathered, Selected
from cosim.algorithms.native_runs import NativeRun
from cosim.algorithms.ordering import step_order
from cosim.errors import LinkError, RunStopped, UnitError
from cosim.system import Connection, SystemStructure, UnitEntry
from cosim.time import MAX_NS, format_ns, to_s
from cosim.unit import EarlyStop, StopRequested
from cosim.units import fmu_kernel

# raised through as they are: a unit of a partition failed, the link to it, a stop request
_PASS = (UnitError, LinkError, RunStopped)
# (input port, source slot or an element adapter of cosim.algorithms.elements, output port,
# delayed)
_Source = tuple[str, Any, str, bool]


@dataclass
class _Slot:
    """Run-time bookkeeping of one unit: held outputs with the time they are valid at."""

    name: str
    entry: UnitEntry
    next_ns: int = 0
    outputs: dict[str, np.ndarray] = field(default_factory=dict)
    out_time: int = 0
    prev_outputs: dict[str, np.ndarray] = field(default_factory=dict)
    sources: list[_Source] = field(default_factory=list)
    steps: int = 0
    feedthrough: bool = True
    period_ns: int = 0
    state_ports: frozenset[str] = frozenset()  # of a feedthrough unit: ports valid at t + dt
    state_time: int = 0  # the time its state ports are valid at

    def read(self, port: str, t_ns: int, delayed: bool) -> np.ndarray:
        """THE read rule: this unit's output `port` as valid at t (see the module docstring)."""
        if port in self.state_ports:
            valid, direct = self.state_time, False
        else:
            valid, direct = self.out_time, self.feedthrough
        if valid > t_ns:
            return self.prev_outputs[port]
        if delayed and direct and valid == t_ns and self.steps:
            return self.prev_outputs[port]
        return self.outputs[port]

    def initial_value(self, port: str, known: set[str]) -> Any:
        """What initialisation passes to a reader (module docstring), None if nothing yet."""
        return self.outputs[port] if self.name in known else None


class _SharedSlot(_Slot):
    """A slot whose outputs are views of the native kernel's buffers: reads (inputs of other
    units, `value`) hand out copies; `reader` does not (its contract: valid until the next
    step)."""

    def read(self, port: str, t_ns: int, delayed: bool) -> np.ndarray:
        return _Slot.read(self, port, t_ns, delayed).copy()


class GaussSeidel(Algorithm):
    """The multi-rate Gauss-Seidel scheduler; owns the slots of the units it was given."""

    def __init__(self, native: bool | None = None) -> None:
        if native is None:
            native = os.environ.get("AFP_COSIM_FMU_KERNEL", "1") != "0"
        self.native = native
        self._items: list[tuple[NativeRun | None, list[_Slot]]] = []
        self.system = SystemStructure()
        self._slots: dict[str, _Slot] = {}
        self._order: list[_Slot] = []
        self._set_up: list[_Slot] = []
        self._known: set[str] = set()
        self.start_ns = 0
        self.stop_ns: int | None = None
        self._stop = MAX_NS
        self.stop_request: EarlyStop | None = None

    # -- building ------------------------------------------------------------------------
    def add_unit(self, name: str, entry: UnitEntry) -> None:
        self.system.units[name] = entry
        desc = entry.description
        self._slots[name] = _Slot(
            name,
            entry,
            feedthrough=desc.feedthrough,
            period_ns=entry.period_ns,
            state_ports=frozenset(desc.state_outputs if desc.feedthrough else ()),
        )

    def connect(self, connection: Connection) -> None:
        self.system.connections.append(connection)
        c = connection
        dst, source = self._slots[c.dst], self._slots[c.src]
        src: Any = source if c.src_elements is None else Selected(source, c.src_elements)
        if c.dst_elements is None:
            dst.sources.append((c.dst_port, src, c.src_port, c.delay))
            return
        gathered = next((s for d, s, _, _ in dst.sources if d == c.dst_port), None)
        if not isinstance(gathered, Gathered):
            entry = dst.entry
            port = entry.description.input(c.dst_port)
            gathered = Gathered(entry.initial_inputs.get(c.dst_port, port.start_value()))
            dst.sources.append((c.dst_port, gathered, "", False))
        gathered.add(c.dst_elements, src, c.src_port, c.delay)

    @property
    def order(self) -> list[str]:
        return step_order(self.system)

    def check_stop(self, start_ns: int, stop_ns: int) -> list[str]:
        """A unit without feedthrough and with `fixed_step` must land on the stop."""
        problems = []
        span = stop_ns - start_ns
        for name, entry in self.system.units.items():
            p, desc = entry.period_ns, entry.description
            if not desc.feedthrough and desc.fixed_step and span % p:
                below = start_ns + (span // p) * p
                problems.append(
                    f"unit {name!r}: its period {format_ns(p)} does not divide the run "
                    f"{format_ns(start_ns)} .. {format_ns(stop_ns)} and it cannot shorten its last "
                    f"step (fixed_step); nearest stops: "
                    f"{format_ns(below)}, {format_ns(below + p)}"
                )
        return problems

    # -- initialisation ------------------------------------------------------------------
    def initialize(self, start_ns: int, stop_ns: int | None = None) -> None:
        self.stop_ns = stop_ns
        self._stop = stop_ns if stop_ns is not None else MAX_NS
        self.setup_units(start_ns)
        self.start_units()

    def setup_units(self, start_ns: int) -> None:
        """First half of initialize: setup and initial inputs of every unit; the initial
        outputs of units without feedthrough are read (a partition proxy needs them apart)."""
        self.start_ns = start_ns
        self._order = [self._slots[n] for n in self.order]
        for slot in self._slots.values():
            slot.next_ns = start_ns
            self._set_up.append(slot)
            self._guard(slot, start_ns, self._setup, slot)
        self._known = set()
        for slot in self._order:
            if not slot.feedthrough:
                self._guard(slot, start_ns, self._read_initial, slot)
                self._known.add(slot.name)

    def start_units(self) -> None:
        """Second half: connected inputs propagated and start(), feedthrough units first."""
        for feedthrough in (True, False):
            for slot in self._order:
                if slot.feedthrough == feedthrough:
                    self._guard(slot, self.start_ns, self._start, slot, self._known)
                    self._known.add(slot.name)
        lib = fmu_kernel.load() if self.native else None
        self._items = native_runs.plan(self._order, lib)
        for run, slots in self._items:
            if run is not None:
                for slot in slots:
                    slot.__class__ = _SharedSlot
                run.attach()

    def _setup(self, slot: _Slot) -> None:
        entry = slot.entry
        entry.unit.setup(entry.parameters, self.start_ns)
        if entry.initial_inputs:
            entry.unit.set_inputs(entry.initial_inputs)

    def _read_initial(self, slot: _Slot) -> None:
        slot.outputs = slot.prev_outputs = slot.entry.unit.get_outputs()
        slot.out_time = slot.state_time = self.start_ns

    def _start(self, slot: _Slot, known: set[str]) -> None:
        unit = slot.entry.unit
        values = {}
        for dst, src, port, _ in slot.sources:
            value = src.initial_value(port, known)
            if value is not None:
                values[dst] = value
        if values:
            unit.set_inputs(values)
        unit.start()
        self._read_initial(slot)

    # -- stepping ------------------------------------------------------------------------
    def next_time(self) -> int:
        return min([s.next_ns for s in self._order])

    def step(self, t_ns: int, final: bool = False) -> None:
        slot = None
        try:
            for run, slots in self._items:
                first = 0
                if run is not None and run.attached:
                    if run.slots[0].next_ns != t_ns:
                        continue  # not due: its units share one period
                    if final or self.stop_request is not None or not run.fits(t_ns, self._stop):
                        run.detach()  # an instant the Python path steps (native_runs)
                    else:
                        slot = slots[0]  # names a failure reading its inputs
                        failed = run.step(t_ns)
                        if failed is None:
                            continue
                        first, phase, status = failed
                        slot = slots[first]
                        self._kernel_failed(run, slot, first, phase, status, t_ns)
                        first += 1
                for slot in slots[first:]:
                    stopping = final or self.stop_request is not None
                    if slot.next_ns == t_ns and (not stopping or slot.feedthrough):
                        self._step(slot, t_ns)
        except _PASS:
            raise
        except Exception as e:
            assert slot is not None
            raise UnitError(slot.name, to_s(t_ns), f"{type(e).__name__}: {e}") from e

    def _kernel_failed(
        self, run: NativeRun, slot: _Slot, k: int, phase: int, status: int, t: int
    ) -> None:
        """Finish unit k's step as the Python path would after that call (module docstring
        of cosim.units.fmu_kernel): an error with the FMU's log, or a requested stop."""
        if phase != fmu_kernel.STEP:
            raise run.units[k].error(phase, status)
        flags = run.kernel.step_flags(k)
        dt = slot.period_ns
        end = t + dt
        try:
            run.units[k].unit.kernel_stepped(status, flags, t, dt)
        except StopRequested as request:
            end = self._requested(slot, t, dt, request)
        self._stepped(slot, t, end)

    def _step(self, slot: _Slot, t: int) -> None:
        unit = slot.entry.unit
        if slot.sources:
            unit.set_inputs({dst: src.read(port, t, dl) for dst, src, port, dl in slot.sources})
        dt = slot.period_ns
        if t + dt > self._stop and not slot.feedthrough:
            dt = self._stop - t  # the last step ends at the stop (module docstring)
        end = t + dt
        try:
            unit.do_step(t, dt)
        except StopRequested as request:
            end = self._requested(slot, t, dt, request)
        self._stepped(slot, t, end)

    def _requested(self, slot: _Slot, t: int, dt: int, request: StopRequested) -> int:
        """The end of a step whose unit asked the run to stop (module docstring)."""
        end = t + dt if request.at_ns is None else request.at_ns
        if not t <= end <= t + dt:
            raise UnitError(
                slot.name,
                to_s(t),
                f"asked to stop at {format_ns(end)}, outside its step "
                f"{format_ns(t)} .. {format_ns(t + dt)}",
            ) from None
        if self.stop_request is None:  # the first request at t names the stop
            self.stop_request = EarlyStop(slot.name, t, request.reason, end)
        return end

    def _stepped(self, slot: _Slot, t: int, end: int) -> None:
        """The outputs of the step from t to end, and the slot's bookkeeping."""
        slot.prev_outputs = slot.outputs
        slot.outputs = slot.entry.unit.get_outputs()
        slot.out_time = t if slot.feedthrough else end
        slot.state_time = end
        slot.steps += 1
        slot.next_ns = end if self.stop_request is None else MAX_NS

    def value(self, unit: str, port: str, t_ns: int) -> np.ndarray:
        return self._slots[unit].read(port, t_ns, False)

    def reader(self, unit: str, port: str) -> Callable[[int], np.ndarray]:
        # the plain rule, also for a shared slot: a reader's value is valid until the next
        # step (cosim.algorithms.base), the recorder copies it into its block at once
        return partial(_Slot.read, self._slots[unit], port, delayed=False)

    def step_counts(self) -> dict[str, int]:
        return {n: s.steps for n, s in self._slots.items()}

    def end(self) -> None:
        for slot in self._set_up:
            try:
                slot.entry.unit.end()
            except Exception:  # noqa: BLE001 - end() must not raise; never mask the first error
                pass
        self._set_up.clear()

    # -- whole-system state ----------------------------------------------------------------
    def save_state(self) -> Any:
        """Every unit's state plus the scheduler's bookkeeping (UnitError if a unit cannot)."""
        units = {}
        for slot in self._order:
            if not slot.entry.unit.supports_state:
                raise UnitError(slot.name, to_s(slot.next_ns), "cannot save its state")
            units[slot.name] = slot.entry.unit.save_state()
        book = {
            n: (
                s.next_ns,
                {p: np.array(v) for p, v in s.outputs.items()},
                (s.out_time, s.state_time),
                {p: np.array(v) for p, v in s.prev_outputs.items()},
                s.steps,
            )
            for n, s in self._slots.items()
        }
        return units, book

    def restore_state(self, state: Any) -> None:
        units, book = state
        self.stop_request = None
        for name, unit_state in units.items():
            self._slots[name].entry.unit.restore_state(unit_state)
        for name, (next_ns, outputs, (out_time, state_time), prev, steps) in book.items():
            s = self._slots[name]
            s.next_ns, s.outputs, s.out_time, s.state_time, s.prev_outputs, s.steps = (
                next_ns,
                dict(outputs),
                out_time,
                state_time,
                dict(prev),
                steps,
            )
        for run, _ in self._items:
            if run is not None:
                run.attached = False
                run.attach()  # the restored values into the kernel's buffers

    @staticmethod
    def _guard(slot: _Slot, t: int, fn: Callable[..., None], *args: Any) -> None:
        try:
            fn(*args)
        except _PASS:
            raise
        except Exception as e:
            raise UnitError(slot.name, to_s(t), f"{type(e).__name__}: {e}") from e
