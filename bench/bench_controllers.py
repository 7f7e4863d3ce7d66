"""Per-step cost of every registry controller exported as an FMI 2.0 FMU, in one run.

    .venv/bin/python bench/bench_controllers.py [--steps N] [--repeat R] [NAME ...]

For each controller (default: all of controllers/registry.py), microseconds per step, best of
R rounds of N steps, the controllers interleaved round by round so a busy spell of a shared
machine hits all alike:
  doStep          the raw ctypes fmi2DoStep: the generated C of the step function
  FmuUnit cycle   set_inputs + do_step + get_outputs through the unit the master uses
The inputs are the ports' start values with a small constant error on the measured positions,
so every law (and every network's adaptation) does its full work at each step. Also printed:
the state size n_x, which for the neural SMCs is dominated by the network parameters.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from controllers import registry
from controllers.spec import StepFunction
from cosim.units.fmu import FmuUnit
from fmus.build import build_fmu


def inputs_of(step: StepFunction) -> dict[str, np.ndarray]:
    values = {p.name: np.array(p.start_value(), float) for p in step.inputs}
    for name in ("q", "pose", "theta", "z", "e", "force"):
        if name in values:
            values[name] = values[name] + 1e-3
    return values


class Subject:
    """One started FMU unit of a controller and its timed calls."""

    def __init__(self, name: str):
        self.name = name
        self.step = registry.factory(name)()
        self.dt = float(self.step.default_parameters()[0])
        self.unit = FmuUnit(name, build_fmu(self.step, 2), feedthrough=True)
        self.unit.setup({}, 0)
        self.unit.set_inputs(inputs_of(self.step))
        self.unit.start()
        self.api = self.unit._api  # the thin FMI layer the unit itself uses
        self.k = 0
        self.inputs = inputs_of(self.step)
        self.best = {"doStep": float("inf"), "FmuUnit cycle": float("inf")}

    def round(self, steps: int) -> None:
        do = self.api.do_step
        t0 = time.perf_counter()
        for _ in range(steps):
            do(self.k * self.dt, self.dt)
            self.k += 1
        self.best["doStep"] = min(self.best["doStep"], (time.perf_counter() - t0) / steps)
        unit, dt_ns = self.unit, round(self.dt * 1e9)
        t0 = time.perf_counter()
        for _ in range(steps):
            unit.set_inputs(self.inputs)
            unit.do_step(round(self.k * self.dt * 1e9), dt_ns)
            unit.get_outputs()
            self.k += 1
        self.best["FmuUnit cycle"] = min(
            self.best["FmuUnit cycle"], (time.perf_counter() - t0) / steps
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="controllers (default: all registered)")
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    subjects = [Subject(n) for n in (args.names or registry.names())]
    for _ in range(args.repeat):
        for s in subjects:
            s.round(args.steps)
    print(f"{'controller':<16} {'n_x':>5} {'doStep (us)':>12} {'FmuUnit cycle (us)':>19}")
    for s in subjects:
        ds, cyc = (s.best[k] * 1e6 for k in ("doStep", "FmuUnit cycle"))
        print(f"{s.name:<16} {s.step.n_x:>5} {ds:>12.2f} {cyc:>19.2f}")
        s.unit.end()


if __name__ == "__main__":
    main()
