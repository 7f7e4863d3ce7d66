"""One configurable mock unit for the master's own tests (libcosim style): small functions
define its outputs; it records every step it was asked to make and the inputs it saw."""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from cosim.unit import Port, Unit, UnitDescription

OutputFn = Callable[[float, dict[str, np.ndarray]], dict[str, np.ndarray]]


class MockUnit(Unit):
    """Outputs = fn(time, inputs) with time = t (feedthrough) or t + dt (no feedthrough)."""

    def __init__(
        self,
        name: str,
        inputs: Mapping[str, int] | None = None,
        outputs: Mapping[str, int] | None = None,
        fn: OutputFn | None = None,
        feedthrough: bool = True,
        fail_at: float | None = None,
    ):
        super().__init__(name)
        self.in_sizes = dict(inputs or {})
        self.out_sizes = dict(outputs or {"y": 1})
        self.fn = fn or (lambda t, u: {k: np.full(n, t) for k, n in self.out_sizes.items()})
        self.feedthrough = feedthrough
        self.fail_at = fail_at
        self.log: list[tuple[float, float, dict[str, np.ndarray]]] = []
        self.ended = False
        self.started_with: dict[str, np.ndarray] | None = None  # inputs seen by start()
        self._start_s = 0.0
        self._u: dict[str, np.ndarray] = {}
        self._y: dict[str, np.ndarray] = {}

    def describe(self) -> UnitDescription:
        return UnitDescription(
            inputs=tuple(Port(k, n) for k, n in self.in_sizes.items()),
            outputs=tuple(Port(k, n) for k, n in self.out_sizes.items()),
            feedthrough=self.feedthrough,
            kind="mock",
        )

    def setup(self, parameters, start_ns: int) -> None:
        self._start_s = start_ns / 1e9
        self._u = {k: np.zeros(n) for k, n in self.in_sizes.items()}
        self._y = self.fn(start_ns / 1e9, self._u)

    def set_inputs(self, values) -> None:
        self._u.update({k: np.array(v, float) for k, v in values.items()})

    def start(self) -> None:
        """Feedthrough: outputs at the start time from the inputs at start (an FMU computing
        its outputs in initialisation mode); no feedthrough: the state decides, unchanged."""
        self.started_with = {k: v.copy() for k, v in self._u.items()}
        if self.feedthrough:
            self._y = self.fn(self._start_s, self._u)

    def do_step(self, t_ns: int, dt_ns: int) -> None:
        t, dt = t_ns / 1e9, dt_ns / 1e9
        if self.fail_at is not None and t >= self.fail_at:
            raise RuntimeError("solver did not converge")
        self.log.append((t, dt, {k: v.copy() for k, v in self._u.items()}))
        self._y = self.fn(t if self.feedthrough else t + dt, self._u)

    def get_outputs(self) -> dict[str, np.ndarray]:
        return {k: v.copy() for k, v in self._y.items()}

    def end(self) -> None:
        self.ended = True
