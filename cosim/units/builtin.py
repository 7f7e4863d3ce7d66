"""Base of small built-in Python units: holds parameters and inputs, checks sizes once."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from cosim.unit import Unit, UnitDescription


class BuiltinUnit(Unit):
    """Subclasses define `describe()`, `configure()` (after parameters are known) and
    `compute(t_s)` -> outputs. Parameters are float vectors, broadcast from scalars."""

    tunable = True  # parameters are plain vectors: `configure` re-derives what they feed

    def __init__(self, name: str):
        super().__init__(name)
        self.params: dict[str, np.ndarray] = {}
        self.inputs: dict[str, np.ndarray] = {}
        self._outputs: dict[str, np.ndarray] = {}

    def setup(self, parameters: Mapping[str, np.ndarray], start_ns: int) -> None:
        desc = self.describe()
        self.params = {p.name: p.start_value() for p in desc.parameters}
        self._take(parameters)
        self.inputs = {p.name: p.start_value() for p in desc.inputs}
        self.configure()
        self._outputs = self.compute(start_ns / 1e9)

    def set_parameters(self, values: Mapping[str, np.ndarray]) -> None:
        self._take(values)
        self.configure()

    def _take(self, values: Mapping[str, np.ndarray]) -> None:
        desc = self.describe()
        for key, value in values.items():
            port = desc.parameter(key)
            self.params[key] = np.broadcast_to(np.asarray(value, float), (port.size,)).copy()

    def configure(self) -> None:  # noqa: B027 - optional hook
        """Derive whatever `compute` needs from `self.params`."""

    def set_inputs(self, values: Mapping[str, np.ndarray]) -> None:
        self.inputs.update(values)

    def do_step(self, t_ns: int, dt_ns: int) -> None:
        self._outputs = self.compute(t_ns / 1e9)

    def get_outputs(self) -> dict[str, np.ndarray]:
        return self._outputs

    def compute(self, t: float) -> dict[str, np.ndarray]:
        raise NotImplementedError

    def describe(self) -> UnitDescription:
        raise NotImplementedError
