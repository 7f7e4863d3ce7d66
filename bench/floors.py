"""Floors of the benchmarks: what the same work costs with nothing of ours around it.

- the Exudyn floor: the plant's own model and solver stepped by `LockstepSolver.advance`
  (SolveSteps and the few attribute sets it needs) from the start with the start inputs held,
  back to the start state every HOLD_STEPS steps (no controller), no unit, no master;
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


HOLD_STEPS = 100
"""Steps of the Exudyn floor between returns to the start state (0.1 s at 1 ms)."""


def exudyn_floor_us(unit, steps: int, dt_s: float, repeat: int) -> float | None:
    """SolveSteps of a set-up and started lockstep plant from its start state with its start
    inputs held, no unit code around it; None if not a lockstep plant.

    Held inputs are no control: a plant that needs its controller (the 6-RSS robot on its
    joint PID holds its static torques and drifts off until Newton fails after ~1.1 s) cannot
    run `steps` such steps in one go. So the solver returns to the start state (Exudyn
    Get/SetSystemState, in the timing: ~0.03 us per step) every HOLD_STEPS steps: a feasible
    motion near the start, where an implicit solver needs no more Newton iterations than in
    the scenario's motion, so this stays a floor."""
    stepper = getattr(unit, "_stepper", None) or getattr(unit, "stepper", None)
    if stepper is None:
        return None
    substeps = getattr(unit, "substeps", 1)
    start = stepper.save_state()

    def run() -> int:
        for first in range(0, steps, HOLD_STEPS):
            stepper.restore_state(start)
            t = stepper.time_s
            for k in range(1, min(HOLD_STEPS, steps - first) + 1):
                stepper.advance(t + k * dt_s, substeps, dt_s / substeps)
        return steps

    return best_us(run, repeat)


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
