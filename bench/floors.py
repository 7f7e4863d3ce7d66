"""Floors of the benchmarks: what the same work costs with nothing of ours around it.

- the Exudyn floor: the plant's own model and solver, `LockstepSolver.advance` (SolveSteps and
  the few attribute sets it needs) timed alone while the plant replays its steps and inputs
  of the scenario run (the same motion), no unit code, no master;
- the FMU floor: the FMU's own fmi2DoStep called through its function pointer in a loop, no
  inputs set, no outputs read (FMI 3.0 units: not measured);
- the master floor: the same system structure (units, periods, connections) with every unit
  replaced by one that does nothing, through the real master: what scheduling costs alone.

Each is a best of `repeat` in microseconds per step of the unit (per base step for the master).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from cosim.execution import Execution
from cosim.system import SystemStructure
from cosim.unit import Unit, UnitDescription


def best_us(fn: Callable[[], int], repeat: int) -> float:
    """min over `repeat` runs of fn's wall time / the step count it returns, in us."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        steps = fn()
        best = min(best, (time.perf_counter() - t0) / steps)
    return best * 1e6


class NullUnit(Unit):
    """The ports and timing of another unit; does nothing, outputs zeros."""

    def __init__(self, name: str, description: UnitDescription):
        super().__init__(name)
        self._desc = description
        self._zeros = {p.name: np.zeros(p.size, dtype=p.dtype) for p in description.outputs}

    def describe(self) -> UnitDescription:
        return self._desc

    def setup(self, parameters, start_ns):
        pass

    def set_inputs(self, values):
        pass

    def do_step(self, t_ns, dt_ns):
        pass

    def get_outputs(self):
        return self._zeros


def master_floor_us(system: SystemStructure, steps: int, base_ns: int, repeat: int) -> float:
    """The master alone on `system`'s structure, per base step (no recorder)."""

    def run() -> int:
        null = SystemStructure()
        for name, e in system.units.items():
            null.add(NullUnit(name, e.description), e.period_ns)
        for c in system.connections:
            null.connect(c.src, c.src_port, c.dst, c.dst_port, delay=c.delay)
        Execution(null, 0, steps * base_ns).run()
        return steps

    return best_us(run, repeat)


Replay = list[tuple[int, int, dict[str, np.ndarray]]]
"""A unit's steps in a run: (t_ns, dt_ns, the inputs set since the step before)."""


def exudyn_floor_us(unit, replay: Replay, repeat: int) -> float | None:
    """SolveSteps of a lockstep plant on the scenario's own motion; None if not such a plant.

    From its start state the unit replays the steps and inputs it had in the scenario
    (`replay`), so it moves exactly as it did there, and only its `LockstepSolver.advance`
    calls are timed: the solver with no unit code around it. (Holding the start inputs
    instead is no floor: the 6-RSS plant without its controller drifts off and Newton fails
    after ~1.1 s, and near rest its Newton steps fail the relative test more often.)"""
    stepper = getattr(unit, "_stepper", None) or getattr(unit, "stepper", None)
    if stepper is None or not replay:
        return None
    start = unit.save_state()
    solve, spent = stepper.advance, [0.0]

    def timed(*args) -> None:
        t0 = time.perf_counter()
        solve(*args)
        spent[0] += time.perf_counter() - t0

    best = float("inf")
    stepper.advance = timed
    try:
        for _ in range(repeat):
            unit.restore_state(start)
            spent[0] = 0.0
            for t_ns, dt_ns, inputs in replay:
                if inputs:
                    unit.set_inputs(inputs)
                unit.do_step(t_ns, dt_ns)
            best = min(best, spent[0] / len(replay))
    finally:
        del stepper.advance
    return best * 1e6


def fmu_floor_us(unit, steps: int, dt_s: float, repeat: int) -> float | None:
    """fmi2DoStep through its function pointer, of a started FMU unit (or of the FMU a
    controller unit wraps); None if not one."""
    unit = getattr(unit, "_fmu", None) or unit
    api = getattr(unit, "_fmi", None)
    if api is None or getattr(api, "version", None) != 2:
        return None
    do_step, instance = api.function("fmi2DoStep"), api.c
    clock = [0.0]

    def run() -> int:
        t = clock[0]
        for _ in range(steps):
            do_step(instance, t, dt_s, 1)
            t += dt_s
        clock[0] = t
        return steps

    return best_us(run, repeat)
