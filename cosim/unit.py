"""The unit contract: every participant of a co-simulation is a Unit, whatever runs it.

An FMU (via fmpy), an Exudyn plant, a small built-in Python unit or a remote unit on another
computer all implement this one interface; the master never touches a unit any other way.

Lifecycle (the master calls, in this order; modelled on libcosim's `slave` and mosaik's API)::

    unit = SomeUnit(name, **config)     construct: cheap, validates config, no heavy resources
    unit.describe()                     any time: ports as data (UnitDescription)
    unit.setup(parameters, start_ns)    instantiate/allocate; parameters: {name: ndarray}
    unit.set_inputs({port: ndarray})    initial inputs (ports not set keep their start values)
    unit.start()                        initialisation done; get_outputs() valid at start time
    repeat:
        unit.set_inputs({...})          sample-and-hold: inputs stay until set again
        unit.do_step(t_ns, dt_ns)       advance from t to t + dt
        unit.get_outputs()              {port: ndarray}
    unit.end()                          release resources; always called, also after a failure

Output timing (`UnitDescription.feedthrough`):
    True  -> after do_step(t, dt) the outputs are the values AT t, computed from inputs at t
             (controllers, estimators, signal sources). Readers at t must wait for this unit.
    False -> after do_step(t, dt) the outputs are the values at t + dt and depend only on the
             unit's state (plants). Such a unit breaks algebraic loops.

Initialisation (what the master guarantees before the first step; libcosim does the same):
    setup() and the initial inputs of every unit first; then connected outputs propagate in
    dependency order: a unit without feedthrough must report its initial outputs after setup()
    (they depend on its state only) and every reader gets them; feedthrough units get their
    connected inputs and start, in topological order, passing their outputs on to their
    readers; units without feedthrough start last, with every connected input at its value at
    the start time. So a feedthrough unit's outputs must be valid when start() returns,
    computed from the inputs it was given (an FMU computes them in initialisation mode;
    a unit whose outputs only a step can compute breaks its readers' start).

The stop: at the stop instant the feedthrough units due then step (their outputs AT the stop);
a unit without feedthrough never steps past the stop: if its period does not divide the run
its last step is shorter and ends at the stop, unless `fixed_step` says it cannot (then the
run is refused before it starts).

Failure contract: any exception raised by a unit method makes the unit broken. The master wraps
it in `UnitError(unit, time, cause)`, stops the run, calls `end()` on every unit (end must not
raise), and keeps what was recorded. `get_outputs` must return arrays the caller may keep: the
unit must not mutate them afterwards (return copies or fresh arrays).

State (optional): `save_state()` returns an opaque snapshot, `restore_state(s)` returns the unit
to it (FMI get/set FMU state, Exudyn Get/SetSystemState); `supports_state` says whether it works.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cosim.errors import PortError


@dataclass(frozen=True)
class Port:
    """A named vector port (`tau[6]`). `unit` is an SI symbol ('rad', 'N.m'); '' = none.

    `dtype` is the NumPy name of the element type the port's values carry ("float64" unless
    said otherwise; FMU variables of other FMI types use "int32", "int64", "uint8", "bool", ...).
    Values keep that type through the master and the recorder, so an Int64 is never rounded
    through a float.
    """

    name: str
    size: int = 1
    unit: str = ""
    description: str = ""
    start: tuple[Any, ...] = ()
    dtype: str = "float64"

    def start_value(self) -> np.ndarray:
        """The start value as a vector of `size` in the port's dtype (zeros if none given)."""
        if not self.start:
            return np.zeros(self.size, dtype=self.dtype)
        value = np.asarray(self.start, dtype=self.dtype)
        return np.broadcast_to(value, (self.size,)).copy()


@dataclass(frozen=True)
class UnitDescription:
    """What a unit is, as data: its ports and parameters, and its output timing."""

    inputs: tuple[Port, ...] = ()
    outputs: tuple[Port, ...] = ()
    parameters: tuple[Port, ...] = ()
    feedthrough: bool = True
    kind: str = ""
    info: Mapping[str, Any] = field(default_factory=dict)
    fixed_step: bool = False  # True: do_step only with dt = period (no shortened last step)

    def input(self, name: str) -> Port:
        return _find(self.inputs, name, "input")

    def output(self, name: str) -> Port:
        return _find(self.outputs, name, "output")

    def parameter(self, name: str) -> Port:
        return _find(self.parameters, name, "parameter")


def _find(ports: tuple[Port, ...], name: str, what: str) -> Port:
    for p in ports:
        if p.name == name:
            return p
    known = ", ".join(p.name for p in ports) or "none"
    raise PortError(f"no {what} named {name!r} (known: {known})")


class Unit(ABC):
    """Base class of every unit; see the module docstring for the lifecycle and failure rules."""

    supports_state: bool = False

    def __init__(self, name: str):
        self.name = name

    @abstractmethod
    def describe(self) -> UnitDescription:
        """Ports, parameters and output timing, as data."""

    @abstractmethod
    def setup(self, parameters: Mapping[str, np.ndarray], start_ns: int) -> None:
        """Instantiate with parameter values (only those given; others keep defaults)."""

    @abstractmethod
    def set_inputs(self, values: Mapping[str, np.ndarray]) -> None:
        """Set input ports (float64 vectors of the declared sizes)."""

    def start(self) -> None:  # noqa: B027 - optional hook
        """End of initialisation: outputs are valid at the start time afterwards."""

    @abstractmethod
    def do_step(self, t_ns: int, dt_ns: int) -> None:
        """Advance from t to t + dt."""

    @abstractmethod
    def get_outputs(self) -> dict[str, np.ndarray]:
        """Current output values (fresh arrays)."""

    def end(self) -> None:  # noqa: B027 - optional hook
        """Release resources. Must not raise; called also after a failure."""

    def save_state(self) -> Any:
        raise NotImplementedError(f"unit {self.name!r} cannot save its state")

    def restore_state(self, state: Any) -> None:
        raise NotImplementedError(f"unit {self.name!r} cannot restore a state")
