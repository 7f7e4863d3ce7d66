"""Runs of FMU units that the native kernel (cosim.units.fmu_kernel) steps inside Gauss-Seidel.

A run is a stretch of consecutive units of the step order, all eligible FMUs (Float64 ports)
at the same period: they are due at the same instants and step one after the other, so each
connection between two of them reads, at every instant, the same one of its source's two
output buffers. The read rule (`_Slot.read` in gauss_seidel) decides which, once, here:

- a source earlier in the run has stepped at t: a feedthrough port gives the value AT t
  (current), unless read through a `delay`; a state port and a unit without feedthrough
  are valid at t + dt, so the reader gets their previous value;
- a source later in the run (or the reader itself) has not stepped at t yet: its current
  value, which is valid at t.

Inputs from outside the run (Python units, other runs) are read by the read rule in Python and
written into the FMU's input array before the C call. The slots keep their bookkeeping; their
`outputs` / `prev_outputs` are views of the kernel's two buffers, swapped after each step (a
shared slot hands out copies, so nobody keeps a view that the next step overwrites).
The run steps natively only at ordinary instants; at the stop instant, after a stop request,
when a last step would be shortened, or after any call that did not return OK, its slots are
detached (their values copied out) and the Python path steps them, as it steps every unit
when no C compiler is available. `attach` (after a restored state) puts them back.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cosim.algorithms.elements import Gathered, Selected
from cosim.units.fmu_kernel import Copy, Kernel, KernelUnit, fmu_of, ineligible

# (view of the input's elements, source, output port, delayed): read in Python before a step
_Feed = tuple[np.ndarray, Any, str, bool]


def plan(order: list[Any], lib: Any) -> list[tuple[NativeRun | None, list[Any]]]:
    """The step order cut into native runs and stretches the Python path steps."""
    items: list[tuple[NativeRun | None, list[Any]]] = []
    stretch: list[Any] = []

    def close() -> None:
        if stretch:
            items.append((NativeRun(list(stretch), lib), list(stretch)))
            stretch.clear()

    for slot in order:
        if lib is None or ineligible(slot.entry.unit) is not None:
            close()
            if items and items[-1][0] is None:
                items[-1][1].append(slot)
            else:
                items.append((None, [slot]))
            continue
        if stretch and stretch[0].period_ns != slot.period_ns:
            close()
        stretch.append(slot)
    close()
    return items


class NativeRun:
    """Consecutive FMU slots of one period, stepped by one kernel call per instant."""

    def __init__(self, slots: list[Any], lib: Any):
        self.slots = slots
        self.period = slots[0].period_ns
        self.h = self.period / 1e9
        self.units = [KernelUnit(fmu) for s in slots if (fmu := fmu_of(s.entry.unit))]
        self._index = {s.name: k for k, s in enumerate(slots)}
        self.feeds: list[_Feed] = []
        self.scattered: list[tuple[np.ndarray, np.ndarray, Any, str, bool]] = []  # not a slice
        self._bases: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        for k, (slot, unit) in enumerate(zip(slots, self.units, strict=True)):
            copies: list[Copy] = []
            for dst, src, port, delayed in slot.sources:
                self._wire(k, dst, src, port, delayed, copies)
            unit.set_copies(copies, bool(slot.sources))
        self.kernel = Kernel(lib, self.units, self.h)
        self.apis = [u.api for u in self.units]
        self.all_feedthrough = all(s.feedthrough for s in slots)
        self.attached = False

    # -- wiring ----------------------------------------------------------------------------
    def _wire(self, k: int, dst: str, src: Any, port: str, delayed: bool, copies: list) -> None:
        flat, s = self.units[k].inputs[dst]
        whole = np.arange(s.start, s.stop)
        if not isinstance(src, Gathered):
            self._elements(k, flat, s, whole, src, port, delayed, copies)
            return
        fed = np.zeros(s.stop - s.start, dtype=bool)
        for index, source, src_port, dl in src.parts:
            self._elements(k, flat, s.start + index, s.start + index, source, src_port, dl, copies)
            fed[index] = True
        if not fed.all():  # elements nothing feeds keep the input's initial value
            self._bases.append((flat, whole[~fed], src.base[~fed]))

    def _elements(
        self, k: int, flat: np.ndarray, where: Any, dst: np.ndarray, source: Any, port: str,
        delayed: bool, copies: list,
    ) -> None:  # fmt: skip
        """Input elements `dst` of unit k fed by `source.port`: copies, or a feed."""
        slot, pick = (source.slot, source.index) if isinstance(source, Selected) else (source, None)
        j = self._index.get(slot.name)
        if j is None:
            if isinstance(where, slice):
                self.feeds.append((flat[where], source, port, delayed))
            else:
                self.scattered.append((flat, where, source, port, delayed))
            return
        out = self.units[j].offsets[port]
        src = np.arange(out.start, out.stop) if pick is None else out.start + pick
        which = self._which(j, k, slot, port, delayed)
        start = 0
        for i in range(1, len(dst) + 1):  # runs of consecutive elements: one Copy each
            if i == len(dst) or dst[i] != dst[i - 1] + 1 or src[i] != src[i - 1] + 1:
                copies.append(Copy(j, which, int(src[start]), int(dst[start]), i - start))
                start = i

    @staticmethod
    def _which(j: int, k: int, slot: Any, port: str, delayed: bool) -> int:
        """The read rule for unit k reading unit j of the run (module docstring): 1 when it
        reads the previous buffer."""
        if j >= k:
            return 0
        return int(delayed or not slot.feedthrough or port in slot.state_ports)

    # -- stepping --------------------------------------------------------------------------
    def fits(self, t_ns: int, stop_ns: int) -> bool:
        """At an instant the run is due: no last step to shorten (module docstring)."""
        return self.all_feedthrough or t_ns + self.period <= stop_ns

    def step(self, t_ns: int) -> tuple[int, int, int] | None:
        """Step the run at t; None, or (index, phase, status) of the call that did not return
        OK (the run is then detached; the units before it stepped)."""
        t = t_ns / 1e9
        for api in self.apis:
            api.time = t
        for target, source, port, delayed in self.feeds:
            target[...] = source.read(port, t_ns, delayed)
        for flat, index, source, port, delayed in self.scattered:
            flat[index] = source.read(port, t_ns, delayed)
        kernel = self.kernel
        kernel.args.t = t
        k = kernel.step()
        end = t_ns + self.period
        for slot in self.slots if k < 0 else self.slots[:k]:
            slot.outputs, slot.prev_outputs = slot.prev_outputs, slot.outputs
            slot.out_time = t_ns if slot.feedthrough else end
            slot.state_time = end
            slot.steps += 1
            slot.next_ns = end
        if k < 0:
            return None
        self.detach()
        return k, kernel.args.phase, kernel.args.status

    def attach(self) -> None:
        """The slots' values into the kernel's buffers (current: 0), the slots onto them."""
        for slot, unit in zip(self.slots, self.units, strict=True):
            held = (slot.outputs, slot.prev_outputs)
            values = [{p: np.array(v) for p, v in d.items()} for d in held]
            for views, copies in zip(unit.views, values, strict=True):
                for port, view in views.items():
                    view[:] = copies[port]
            slot.outputs, slot.prev_outputs = unit.views
        for flat, index, base in self._bases:
            flat[index] = base
        self.kernel.reset()
        self.attached = True

    def detach(self) -> None:
        """The slots get copies of their values; the Python path steps them from now on."""
        if self.attached:
            for slot in self.slots:
                slot.outputs = {p: np.array(v) for p, v in slot.outputs.items()}
                slot.prev_outputs = {p: np.array(v) for p, v in slot.prev_outputs.items()}
        self.attached = False
