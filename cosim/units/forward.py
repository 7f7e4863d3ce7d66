"""A unit that wraps another and forwards every call: the base of the wrappers that add one
duty to a unit without changing what it computes (serving its outputs to other partitions,
carrying out an event's `action: set`). Attribute reads fall through to the wrapped unit
(fmu_path, raised_ns, ...), so the manifest sees the real unit."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from cosim.unit import Unit, UnitDescription


class Forwarding(Unit):
    """Forwards every Unit call to `inner`; subclasses override what they add to."""

    def __init__(self, inner: Unit):
        super().__init__(inner.name)
        self.inner = inner
        self.supports_state, self.tunable = inner.supports_state, inner.tunable

    def __getattr__(self, name: str) -> Any:  # only called for what this object lacks
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    def describe(self) -> UnitDescription:
        return self.inner.describe()

    def setup(self, parameters: Mapping[str, np.ndarray], start_ns: int) -> None:
        self.inner.setup(parameters, start_ns)

    def set_parameters(self, values: Mapping[str, np.ndarray]) -> None:
        self.inner.set_parameters(values)

    def set_inputs(self, values: Mapping[str, np.ndarray]) -> None:
        self.inner.set_inputs(values)

    def start(self) -> None:
        self.inner.start()

    def do_step(self, t_ns: int, dt_ns: int) -> None:
        self.inner.do_step(t_ns, dt_ns)

    def get_outputs(self) -> dict[str, np.ndarray]:
        return self.inner.get_outputs()

    def end(self) -> None:
        self.inner.end()

    def save_state(self) -> Any:
        return self.inner.save_state()

    def restore_state(self, state: Any) -> None:
        self.inner.restore_state(state)
