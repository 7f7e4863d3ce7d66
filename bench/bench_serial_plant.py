"""Cost per 1 ms step of the M-20iA plant unit, and of the SMC step evaluated in Python.

Run: python bench/bench_serial_plant.py  (prints microseconds per step; never used by tests).
"""

from __future__ import annotations

import time

import numpy as np

from controllers.smc import make_serial_smc
from plant_exudyn.serial_robot import SerialRobotUnit

MS = 1_000_000


def bench_plant(n: int = 3000, **kwargs) -> float:
    """Microseconds per set_inputs + do_step + get_outputs cycle."""
    unit = SerialRobotUnit("robot", **kwargs)
    unit.setup({}, 0)
    unit.start()
    tau = np.zeros(6)
    t0 = time.perf_counter()
    for k in range(n):
        unit.set_inputs({"tau": tau})
        unit.do_step(k * MS, MS)
        unit.get_outputs()
    return (time.perf_counter() - t0) / n * 1e6


def bench_smc(n: int = 3000) -> float:
    smc = make_serial_smc()
    p, xi = smc.default_parameters(), np.zeros(6)
    u = np.linspace(-0.5, 0.5, smc.n_u)
    t0 = time.perf_counter()
    for _ in range(n):
        _, xi = smc.evaluate(u, xi, p)
    return (time.perf_counter() - t0) / n * 1e6


def main() -> None:
    print(f"plant RK44, 1 substep        : {bench_plant():8.1f} us / 1 ms step")
    print(f"plant RK44, 4 substeps       : {bench_plant(substeps=4):8.1f} us / 1 ms step")
    print(
        f"plant TrapezoidalIndex2      : {bench_plant(solver='TrapezoidalIndex2'):8.1f} us / step"
    )
    print(f"SMC step (CasADi VM, Python) : {bench_smc():8.1f} us / step")


if __name__ == "__main__":
    main()
