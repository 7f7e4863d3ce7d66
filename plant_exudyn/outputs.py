"""The outputs of one plant step, with the derived ones computed only when somebody reads them.

A plant reads its state from Exudyn once per step; some outputs are pure functions of what it
read and of the inputs held over the step (the 6-RSS dU_true needs the task Jacobian, ~35 us
of NumPy per 1 ms step, and most scenarios never connect or record it). `StepOutputs` stores
the read values at once and the derived ones as functions of values captured at the step,
evaluated on first read and kept. So a value is the same bytes whenever, and whether, it is
read: its function sees only arrays nobody changes afterwards (the caller must capture
copies), never the Exudyn system, which moves on at the next step.

It is a dict, as `Unit.get_outputs` promises: item reads of stored values are plain dict reads;
every other way of looking at it (get, in, iteration, len, items, copy, ==, pickling) sees
every port, derived ones computed first, in the unit's port order.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

Derived = Callable[[], np.ndarray]


class StepOutputs(dict[str, np.ndarray]):
    """{port: array}: `values` now, `derived` {port: function} on first read; `order` is the
    unit's port order (iteration order once everything is computed)."""

    __slots__ = ("_derived", "_order")

    def __init__(
        self, values: dict[str, np.ndarray], derived: dict[str, Derived], order: tuple[str, ...]
    ):
        super().__init__(values)
        self._derived = derived
        self._order = order

    def __missing__(self, port: str) -> np.ndarray:
        compute = self._derived.pop(port, None)
        if compute is None:
            raise KeyError(port)
        value = compute()
        dict.__setitem__(self, port, value)
        return value

    def _fill(self) -> None:
        if self._derived:
            for port in list(self._derived):
                self.__missing__(port)
            stored = dict(dict.items(self))
            dict.clear(self)
            items = [(p, stored[p]) for p in self._order if p in stored]
            dict.update(self, items)

    def get(self, port: str, default: Any = None) -> Any:  # type: ignore[override]
        return self[port] if port in self else default

    def __contains__(self, port: object) -> bool:
        return dict.__contains__(self, port) or port in self._derived

    def __iter__(self) -> Iterator[str]:
        self._fill()
        return dict.__iter__(self)

    def __len__(self) -> int:
        return dict.__len__(self) + len(self._derived)

    def keys(self):  # type: ignore[override]
        self._fill()
        return dict.keys(self)

    def values(self):  # type: ignore[override]
        self._fill()
        return dict.values(self)

    def items(self):  # type: ignore[override]
        self._fill()
        return dict.items(self)

    def copy(self) -> dict[str, np.ndarray]:  # type: ignore[override]
        self._fill()
        return dict(dict.items(self))

    def __eq__(self, other: object) -> bool:
        self._fill()
        if isinstance(other, StepOutputs):
            other._fill()
        return dict.__eq__(self, other)

    __hash__ = None  # type: ignore[assignment]  # as dict

    def __reduce__(self) -> tuple[Any, ...]:
        return dict, (self.copy(),)  # crosses processes as a plain dict
