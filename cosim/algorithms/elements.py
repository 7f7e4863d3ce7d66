"""Element-wise connections (`src.y[2] -> dst.u`, `src.y -> dst.u[1:3]`) as read sources.

The scheduler keeps one source per connected input, `(input, source, port, delayed)`, and
reads it with `source.read(port, t, delayed)`: the one read rule of the source's slot. The
two adapters here keep that shape, so the stepping code does not change:

- `Selected`: a whole input fed from some elements of an output: the slot's value at t,
  indexed.
- `Gathered`: an input fed element-wise by one or more connections: its initial value with
  each connection's elements written in, each read by the rule of its own source.

Both also answer `initial_value` (what initialisation propagates; see gauss_seidel).
"""

from __future__ import annotations

from typing import Any

import numpy as np


class Selected:
    """Elements `index` of a source slot's output (0-based indices)."""

    def __init__(self, slot: Any, index: tuple[int, ...]):
        self.slot, self.index = slot, np.asarray(index, dtype=np.intp)
        self.name = slot.name

    def read(self, port: str, t_ns: int, delayed: bool) -> np.ndarray:
        return self.slot.read(port, t_ns, delayed)[self.index]

    def initial_value(self, port: str, known: set[str]) -> Any:
        value = self.slot.initial_value(port, known)
        return None if value is None else value[self.index]


class Gathered:
    """An input assembled from element-wise connections over its held initial value."""

    def __init__(self, base: np.ndarray):
        self.base = np.array(base)
        self.parts: list[tuple[np.ndarray, Any, str, bool]] = []  # (dst index, source, port, delay)
        self.name = ""

    def add(self, dst_index: tuple[int, ...], source: Any, port: str, delayed: bool) -> None:
        self.parts.append((np.asarray(dst_index, dtype=np.intp), source, port, delayed))

    def read(self, port: str, t_ns: int, delayed: bool) -> np.ndarray:
        out = self.base.copy()
        for index, source, src_port, dl in self.parts:
            out[index] = source.read(src_port, t_ns, dl)
        return out

    def initial_value(self, port: str, known: set[str]) -> Any:
        out, found = self.base.copy(), False
        for index, source, src_port, _ in self.parts:
            value = source.initial_value(src_port, known)
            if value is not None:
                out[index] = value
                found = True
        return out if found else None
