"""The execution: owns the timeline, the observers and the error policy (libcosim's `execution`).

How units are stepped and what they read is the algorithm's business (cosim.algorithms; the
multi-rate Gauss-Seidel scheduler by default); the execution drives it from start to stop:

    initialise (algorithm) -> observers start -> {step the instant; observers see it}* until
    the stop -> the stop instant: feedthrough units evaluated AT the stop, observers see it ->
    every unit ended, every observer finished (also after a failure or an interrupt).

A unit that asks the run to end (cosim.unit.StopRequested) makes its instant the stop
instant: the algorithm finishes that instant as a stop, the observers see it, and the run ends
normally with `terminated_by` (cosim.unit.EarlyStop) saying who, when and why.

Rows are consistent: every value an observer reads at t is the value valid at t, for every
unit, the stop instant included. Error policy: a unit that raises stops the run with a UnitError
naming it, the time and the cause; an observer that raises stops it with an ObserverError naming
the observer (a full disk is the recorder's failure, not a unit's). What was recorded stays.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np

from cosim.algorithms.base import Algorithm
from cosim.algorithms.gauss_seidel import GaussSeidel
from cosim.errors import CosimError, ObserverError, UnitError, WiringError
from cosim.system import SystemStructure
from cosim.time import to_s
from cosim.unit import EarlyStop


class Observer(Protocol):
    """Reads the system at instants; never writes. Lifecycle: start -> observe* -> finish.

    An observer may set `name` (used in ObserverError messages); it raises CosimError subclasses
    on purpose (a recorder stopping a run on a non-finite output raises UnitError for it)."""

    def start(self, execution: Execution) -> None: ...

    def observe(self, t_ns: int, execution: Execution) -> None: ...

    def finish(self, execution: Execution, error: BaseException | None) -> None: ...


class Execution:
    """Runs a SystemStructure from start to stop. Single use: build, `run()`, read results."""

    def __init__(
        self,
        system: SystemStructure,
        start_ns: int,
        stop_ns: int,
        observers: Sequence[Observer] = (),
        on_instant: Callable[[int], None] | None = None,
        algorithm: Algorithm | None = None,
    ):
        if stop_ns <= start_ns:
            raise WiringError("stop time must be after start time")
        self.system = system
        self.start_ns = start_ns
        self.stop_ns = stop_ns
        self.observers = list(observers)
        self.on_instant = on_instant
        self.algorithm = algorithm if algorithm is not None else GaussSeidel()
        for name, entry in system.units.items():
            self.algorithm.add_unit(name, entry)
        for c in system.connections:
            self.algorithm.connect(c)
        problems = self.algorithm.check_stop(start_ns, stop_ns)
        if problems:
            raise WiringError("; ".join(problems))
        self.now_ns = start_ns
        self._next_ns = start_ns
        self._stopped = False
        self.terminated_by: EarlyStop | None = None
        self._planned_stop_ns = stop_ns
        self._started: list[Observer] = []
        self.setup_wall_s = 0.0  # wall time of initialisation (FMU builds, unit setup, start)
        self.run_wall_s = 0.0  # wall time of the stepping alone: the real-time factor's base

    # -- reading (observers) -------------------------------------------------------------
    def value(self, unit: str, port: str) -> np.ndarray:
        """The value of an output valid at the current instant."""
        return self.algorithm.value(unit, port, self.now_ns)

    def reader(self, unit: str, port: str) -> Callable[[int], np.ndarray]:
        """`value(unit, port)` as a function of the instant observed, looked up once; its
        array may be overwritten by the next step (copy it to keep it)."""
        return self.algorithm.reader(unit, port)

    def step_counts(self) -> dict[str, int]:
        return self.algorithm.step_counts()

    # -- running -------------------------------------------------------------------------
    def run(self) -> None:
        """Initialise every unit, step to the stop time, end every unit (also on failure)."""
        error: BaseException | None = None
        t0 = time.perf_counter()
        try:
            self.start()
            t1 = time.perf_counter()
            self.setup_wall_s = t1 - t0
            self.advance_to(self.stop_ns)
            self.run_wall_s = time.perf_counter() - t1
        except BaseException as e:  # KeyboardInterrupt too: observers must close cleanly
            error = e
            raise
        finally:
            self.close(error)

    def start(self) -> None:
        """Initialise the units (values propagated), then start the observers."""
        self.algorithm.initialize(self.start_ns, self.stop_ns)
        self._next_ns = self.start_ns
        for obs in self.observers:
            self._notify(obs, obs.start, self)
            self._started.append(obs)

    def advance_to(self, t_ns: int) -> None:
        """Step every instant before t_ns (and the stop instant if t_ns is the stop)."""
        algorithm, t = self.algorithm, self._next_ns
        end = min(t_ns, self.stop_ns)
        while t < end and not self._stopped:
            self.now_ns = t
            algorithm.step(t)
            if algorithm.stop_request is None:
                self._observe(t)
            else:
                self._observe_step(t)
            t = self._next_ns = algorithm.next_time()
        if t_ns >= self.stop_ns and not self._stopped:
            self.now_ns = self.stop_ns
            algorithm.step(self.stop_ns, final=True)
            self._observe_step(self.stop_ns)
            self._stopped = True

    def _observe_step(self, t: int) -> None:
        """Observers see instant t; a stop a unit asked for at t makes t the stop instant
        (`stop_ns` becomes t before the observers see it: they treat it as the stop)."""
        if self.algorithm.stop_request is not None and self.terminated_by is None:
            self.terminated_by = self.algorithm.stop_request
            self.stop_ns = t
            self._stopped = True
        self._observe(t)

    def close(self, error: BaseException | None = None) -> None:
        """End every unit, finish every started observer; an observer's failure to finish
        is raised unless the run already failed (the first error is the one that matters)."""
        self.algorithm.end()
        finish_error = None
        for obs in self._started:
            try:
                self._notify(obs, obs.finish, self, error)
            except CosimError as e:
                finish_error = finish_error or e
        self._started.clear()
        if error is None and finish_error is not None:
            raise finish_error

    def _observe(self, t: int) -> None:
        obs = None
        try:  # one try for all observers: this runs at every instant
            for obs in self.observers:
                obs.observe(t, self)
        except CosimError:
            raise
        except Exception as e:
            raise self._observer_error(obs, e) from e
        if self.on_instant is not None:
            self.on_instant(t)

    def _notify(self, obs: Observer, method: Callable[..., None], *args: Any) -> None:
        try:
            method(*args)
        except CosimError:
            raise
        except Exception as e:
            raise self._observer_error(obs, e) from e

    def _observer_error(self, obs: Any, e: Exception) -> ObserverError:
        name = getattr(obs, "name", None) or type(obs).__name__
        return ObserverError(name, to_s(self.now_ns), f"{type(e).__name__}: {e}")

    # -- whole-system state ----------------------------------------------------------------
    def save_state(self) -> Any:
        """Snapshot of every unit and of the timeline (UnitError if a unit cannot save)."""
        return self.now_ns, self._next_ns, self.algorithm.save_state()

    def restore_state(self, state: Any) -> None:
        """Back to a snapshot of this execution; stepping continues from there."""
        self.now_ns, self._next_ns, inner = state
        self._stopped = False
        self.terminated_by = None
        self.stop_ns = self._planned_stop_ns
        self.algorithm.restore_state(inner)

    def fail(self, unit: str, cause: str) -> None:
        """Observers call this to stop the run on a unit's behalf (e.g. a non-finite output)."""
        raise UnitError(unit, to_s(self.now_ns), cause)
