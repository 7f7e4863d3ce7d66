"""The event unit: evaluates a condition (or a time) and latches `raised` at that instant.

Built by cosim.scenario.events from the `events:` section. Feedthrough: after do_step(t) its
outputs are the values AT t, from the inputs at t, so a reader at t (a `start` input, a unit on
another computer) sees the event at the very instant it was raised. Once raised it stays
raised: an event is an instant, not a level that could chatter.

SetOnEvent carries out `action: set`: it wraps the unit whose parameters or inputs change.

With `stop`, the event also ends the run at the raising instant: do_step raises
cosim.unit.StopRequested, the master finishes that instant and the run ends `terminated`
naming this event.

Lifecycle as every unit (cosim.unit). `raised_ns` is the raising instant (None before), for
the manifest.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from cosim.unit import Port, StopRequested, Unit, UnitDescription
from cosim.units.forward import Forwarding


class SetOnEvent(Forwarding):
    """Wraps unit `inner`: from the step at which event `event` is seen raised (its input
    `<event>_raised`, connected to the event), `values` replace parameters (`tunable` units)
    or unconnected inputs of `inner`. The connection puts the event before `inner` in the step
    order, so a step of `inner` at the raising instant already uses them, in one process and
    across partitions alike."""

    def __init__(self, inner: Unit, event: str, parameters: dict, inputs: dict):
        super().__init__(inner)
        self.event = event
        self.port = input_name(event, "raised")
        self.parameters, self.inputs = parameters, inputs
        self.applied = False

    def describe(self) -> UnitDescription:
        d = self.inner.describe()
        port = Port(self.port, 1, "", f"event {self.event} raised: apply its `set`")
        return dataclasses.replace(d, inputs=(*d.inputs, port))

    def setup(self, parameters: Mapping[str, np.ndarray], start_ns: int) -> None:
        self.applied = False
        self.inner.setup(parameters, start_ns)

    def set_inputs(self, values: Mapping[str, np.ndarray]) -> None:
        values = dict(values)
        raised = values.pop(self.port, None)
        if values:
            self.inner.set_inputs(values)
        if raised is not None and raised[0] > 0.5 and not self.applied:
            self.applied = True
            if self.parameters:
                self.inner.set_parameters(self.parameters)
            if self.inputs:
                self.inner.set_inputs(self.inputs)

    def save_state(self) -> Any:
        return self.inner.save_state(), self.applied

    def restore_state(self, state: Any) -> None:
        inner, self.applied = state
        self.inner.restore_state(inner)


def stop_reason(name: str, when: str | None, at_ns: int | None) -> str:
    """Why event `name` stopped the run (the same text in every partition)."""
    what = when if when else f"at {(at_ns or 0) / 1e9:g} s"
    return f"event {name} ({what})"


def input_name(unit: str, port: str) -> str:
    """The event unit's input port that carries `unit.port`."""
    return f"{unit}_{port}"


class EventUnit(Unit):
    """Outputs `raised` (0 or 1) and `at` (raising time in s, 0 before)."""

    def __init__(self, name: str, condition, at_ns: int | None, sizes: dict, stop: bool = False):
        super().__init__(name)
        self.condition = condition
        self.at_ns = at_ns
        self.sizes = sizes
        self.stop = stop
        self.raised_ns: int | None = None
        self._env: dict[str, np.ndarray] = {}

    def describe(self) -> UnitDescription:
        inputs = tuple(
            Port(input_name(u, p), n, "", f"{u}.{p}") for (u, p), n in self.sizes.items()
        )
        return UnitDescription(
            inputs=inputs,
            outputs=(
                Port("raised", 1, "", "1 from the instant the event was raised on"),
                Port("at", 1, "s", "simulation time the event was raised at (0 before)"),
            ),
            feedthrough=True,
            kind="event",
            may_stop=self.stop,
            info={
                "when": self.condition.text if self.condition else None,
                "at_ns": self.at_ns,
                "stop": self.stop,
            },
        )

    def setup(self, parameters: Mapping[str, np.ndarray], start_ns: int) -> None:
        self.raised_ns = None
        self._env = {p.name: p.start_value() for p in self.describe().inputs}

    def set_inputs(self, values: Mapping[str, np.ndarray]) -> None:
        self._env.update(values)

    def do_step(self, t_ns: int, dt_ns: int) -> None:
        if self.raised_ns is not None or (self.at_ns is not None and t_ns < self.at_ns):
            return
        if self.condition is None or self.condition.test(self._env):
            self.raised_ns = t_ns
            if self.stop:
                when = self.condition.text if self.condition else None
                raise StopRequested(stop_reason(self.name, when, self.at_ns), at_ns=t_ns)

    def get_outputs(self) -> dict[str, np.ndarray]:
        if self.raised_ns is None:
            return {"raised": np.zeros(1), "at": np.zeros(1)}
        return {"raised": np.ones(1), "at": np.array([self.raised_ns / 1e9])}
