"""The algorithm interface (libcosim's `algorithm`): how the units of a system are stepped.

An Execution owns time, observers and the error policy; an Algorithm owns the units' run-time
state and decides who steps when and what each unit reads. The call sequence::

    algo.add_unit(name, entry)* ; algo.connect(connection)*
    algo.initialize(start_ns, stop_ns)      setup, initial values propagated, start
    repeat while algo.next_time() < stop:
        algo.step(t)                        step every unit due at t
    algo.step(stop, final=True)             evaluate what is valid at the stop instant
    algo.end()                              end every unit that was set up (never raises)

After a step, `stop_request` (cosim.unit.EarlyStop) set means a unit asked the run to end:
that instant was finished as a stop instant and nothing steps again.

`value(unit, port, t)` is the read rule: the value of an output valid at instant t. The same
rule feeds the units' inputs and the observers, so a recorded row and the inputs a unit saw at
that instant always agree. A failure inside a unit call is raised as UnitError naming it.
A remote partition plugs in either as a Unit (a proxy) or as an Algorithm wrapping another
one; the Execution and the scheduler never know the difference.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any

import numpy as np

from cosim.system import Connection, UnitEntry
from cosim.unit import EarlyStop


class Algorithm(ABC):
    """Steps a set of units on one integer-nanosecond timeline (see the module docstring)."""

    stop_request: EarlyStop | None = None

    @abstractmethod
    def add_unit(self, name: str, entry: UnitEntry) -> None:
        """Take a unit (before initialize)."""

    @abstractmethod
    def connect(self, connection: Connection) -> None:
        """Take a connection between two added units (before initialize)."""

    @abstractmethod
    def initialize(self, start_ns: int, stop_ns: int | None = None) -> None:
        """Set up every unit, propagate initial values, start every unit. `stop_ns`: the
        stop no unit may step past (None: open-ended, as a partition served from outside)."""

    @abstractmethod
    def next_time(self) -> int:
        """The next instant at which some unit is due."""

    @abstractmethod
    def step(self, t_ns: int, final: bool = False) -> None:
        """Step the units due at t. `final`: t is the stop instant; only units whose step
        yields the value AT t (feedthrough) step, nothing advances past the stop."""

    @abstractmethod
    def value(self, unit: str, port: str, t_ns: int) -> np.ndarray:
        """The value of `unit.port` valid at instant t (the one read rule)."""

    def reader(self, unit: str, port: str) -> Callable[[int], np.ndarray]:
        """`value(unit, port, t)` as a function of t, looked up once (observers' hot path).
        The array it returns may be overwritten by the next step: copy it to keep it."""
        return lambda t_ns: self.value(unit, port, t_ns)

    @abstractmethod
    def end(self) -> None:
        """End every unit that was set up; must not raise."""

    def step_counts(self) -> dict[str, int]:
        """Steps made per unit so far."""
        return {}

    def check_stop(self, start_ns: int, stop_ns: int) -> list[str]:
        """Why this system cannot stop at stop_ns (empty: it can)."""
        return []

    def save_state(self) -> Any:
        raise NotImplementedError(f"{type(self).__name__} cannot save its state")

    def restore_state(self, state: Any) -> None:
        raise NotImplementedError(f"{type(self).__name__} cannot restore a state")
