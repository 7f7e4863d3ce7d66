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
        unit.set_parameters({...})      only if `tunable`, only on an event's `action: set`
        unit.set_inputs({...})          sample-and-hold: inputs stay until set again
        unit.do_step(t_ns, dt_ns)       advance from t to t + dt
        unit.get_outputs()              {port: ndarray}
    unit.end()                          release resources; always called, also after a failure

Output timing, per output port (`UnitDescription.feedthrough`, `.state_outputs`):
    feedthrough port -> after do_step(t, dt) its value is the one AT t, computed from inputs
             at t (controllers, estimators, signal sources). Readers at t wait for the unit.
    state port -> after do_step(t, dt) its value is the one at t + dt; it depends only on the
             unit's state (plants; an FMU output whose ModelStructure dependencies name no
             input). A connection from it breaks algebraic loops.
    `feedthrough` is True when any output port is a feedthrough port; `state_outputs` names
    the state ports of such a unit; a unit with `feedthrough` False has only state ports.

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

Early stop: a model that asks the whole run to end (an FMU that terminates, an event with
`action: stop`) raises `StopRequested(reason, at_ns)` from do_step(t, dt): the step completed
(up to at_ns, t <= at_ns <= t + dt; default t + dt) and its outputs are valid as after any
step. This is not a failure: the master reads the unit's outputs, finishes the instant t as
it finishes the stop instant (the feedthrough units still due at t step, nothing advances past
t), so the last row holds every unit at t by the one read rule, like every other row; then it
calls `end()` on every unit, analyses the results, and the run ends `terminated` naming the
unit, the instant and the reason. The unit is not stepped again. Raised from any other method,
or with at_ns outside [t, t + dt], it is a failure like any other exception. A unit that may
ask declares `may_stop` in its description: a split run then carries the request to the other
partitions, which end at the same instant (cosim.links.partition); an undeclared request ends
only its own partition, and the merged run is `failed`, never silently different.

Failure contract: any other exception raised by a unit method makes the unit broken. The
master wraps it in `UnitError(unit, time, cause)`, stops the run, calls `end()` on every unit
(end must not raise), and keeps what was recorded. `get_outputs` must return arrays the
caller may keep: the unit must not mutate them afterwards (return copies or fresh arrays).

State (optional): `save_state()` returns an opaque snapshot, `restore_state(s)` returns the unit
to it (FMI get/set FMU state, Exudyn Get/SetSystemState); `supports_state` says whether it works.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cosim.errors import CosimError, PortError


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

    def coerce(self, value: Any) -> np.ndarray:
        """`value` (one element or `size`) as a vector in this port's dtype; ValueError when it
        does not fit exactly (1.5 for an integer, 300 for a uint8, 0.5 for a bool)."""
        if self.dtype in ("str", "bytes"):
            items = (
                list(np.ravel(value)) if isinstance(value, list | tuple | np.ndarray) else [value]
            )
            kind = str if self.dtype == "str" else bytes
            if kind is bytes:  # "0x0102ff", as the CSV writes bytes
                items = [_hex_bytes(x) if isinstance(x, str) else x for x in items]
            if not all(isinstance(x, kind) for x in items):
                what = "text" if kind is str else 'bytes (YAML !!binary or "0x" and hex digits)'
                raise ValueError(f"expected {what}, got {value!r}")
            out = np.empty(len(items), dtype=object)
            out[:] = items
            return out
        items = list(np.ravel(np.asarray(value, dtype=object)))
        if len(items) not in (1, self.size):
            raise ValueError(f"expected 1 or {self.size} values, got {len(items)}")
        dt = np.dtype(self.dtype)
        if dt.kind == "b" and not all(isinstance(x, bool | np.bool_) for x in items):
            raise ValueError(f"expected true or false, got {value!r}")
        if dt.kind in "iu":
            info = np.iinfo(dt)
            for x in items:
                if isinstance(x, bool) or not isinstance(x, int | np.integer):
                    if isinstance(x, bool) or float(x) != int(x):
                        raise ValueError(f"expected integers ({self.dtype}), got {x!r}")
                if not info.min <= int(x) <= info.max:
                    raise ValueError(f"{x!r} is outside {self.dtype} ({info.min} .. {info.max})")
            items = [int(x) for x in items]
        if dt.kind in "iub":
            return np.broadcast_to(np.asarray(items, dtype=dt), (self.size,)).copy()
        if any(isinstance(x, bool) or not isinstance(x, int | float | np.number) for x in items):
            raise ValueError(f"expected numbers, got {value!r}")
        return np.broadcast_to(np.asarray(items, dtype=dt), (self.size,)).copy()

    def start_value(self) -> np.ndarray:
        """The start value as a vector of `size` in the port's dtype (zeros if none given;
        text ports: an object array of "" or b"")."""
        if self.dtype in ("str", "bytes"):
            out = np.empty(self.size, dtype=object)
            out[:] = list(self.start) if self.start else ["" if self.dtype == "str" else b""]
            return out
        if not self.start:
            return np.zeros(self.size, dtype=self.dtype)
        value = np.asarray(self.start, dtype=self.dtype)
        return np.broadcast_to(value, (self.size,)).copy()


def _hex_bytes(text: str) -> bytes | str:
    """b"\x01\x02" from "0x0102"; the text itself if it is not of that form."""
    if not text.startswith("0x"):
        return text
    try:
        return bytes.fromhex(text[2:])
    except ValueError:
        return text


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
    state_outputs: tuple[str, ...] = ()  # of a feedthrough unit: its ports valid at t + dt
    unsettable: Mapping[str, str] = field(default_factory=dict)  # name -> why it is not settable
    may_stop: bool = False  # do_step may raise StopRequested (a split run carries it: links)

    def is_state_output(self, name: str) -> bool:
        """True when output `name` is valid at t + dt after do_step(t, dt) (module docstring)."""
        return not self.feedthrough or name in self.state_outputs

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


class StopRequested(CosimError):
    """Raised by `do_step` when the model asks the whole run to end (module docstring: Early
    stop). `at_ns`: the step completed up to this time (None: to t + dt). A CosimError so that
    it stays inside the toolkit's tree, but not a failure: the master turns it into the
    `terminated` final state, never into a UnitError."""

    def __init__(self, reason: str, at_ns: int | None = None):
        self.reason = reason
        self.at_ns = at_ns
        super().__init__(reason)


@dataclass(frozen=True)
class EarlyStop:
    """Who stopped the run, at which instant (the last row), why; `completed_ns`: the time the
    requesting unit's step had reached (at_ns)."""

    unit: str
    t_ns: int
    reason: str
    completed_ns: int


class Unit(ABC):
    """Base class of every unit; see the module docstring for the lifecycle and failure rules."""

    supports_state: bool = False
    tunable: bool = False  # set_parameters works between steps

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

    def set_parameters(self, values: Mapping[str, np.ndarray]) -> None:
        """Change parameters between steps; the next step uses them (only if `tunable`)."""
        raise NotImplementedError(f"unit {self.name!r} cannot change parameters while running")

    def save_state(self) -> Any:
        raise NotImplementedError(f"unit {self.name!r} cannot save its state")

    def restore_state(self, state: Any) -> None:
        raise NotImplementedError(f"unit {self.name!r} cannot restore a state")
