"""Cost of one photogrammetry frame and of one AKF step (run on demand, prints numbers).

python bench/bench_sensor_akf.py

The frame is timed batched (CTrackSensor.measure) and target by target (the reference of
tests/test_photogrammetry.py, the implementation before batching), and as the 29 Hz unit.

The AKF is timed twice: its CasADi function evaluated in Python, and its exported FMU as a unit
stepped by the master at 29 Hz (set inputs + doStep + get outputs, what a scenario pays).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_photogrammetry import reference_measure  # noqa: E402

from controllers.akf import make_akf  # noqa: E402
from plant_exudyn.ctrack import CTrackSensor  # noqa: E402
from plant_exudyn.photogrammetry import CameraConfig  # noqa: E402
from plant_exudyn.reflectors import default_target  # noqa: E402
from plant_exudyn.sensor_unit import PhotogrammetryUnit  # noqa: E402

PERIOD_NS = 34_483_000  # 29 Hz

POSES = {
    "serial_ee": np.array([1.2, 0.1, 1.0, 0.3, -0.2, 0.1]),
    "platform": np.array([0.8, -0.2, 0.6, 0.1, 0.05, -0.1]),
    "base": np.array([0.8, -0.2, 0.3, 0.0, 0.0, 0.0]),
}


def per_call(fn, n: int) -> float:
    """Median over 5 repeats of the mean wall time (s) per call of fn()."""
    runs = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        runs.append((time.perf_counter() - t0) / n)
    return float(np.median(runs))


def best_per_call(fns, n: int, rounds: int = 9) -> list[float]:
    """Best over interleaved rounds of the mean wall time (s) per call of each fn: a shared
    machine's slow spells then hit every candidate alike."""
    best = [float("inf")] * len(fns)
    for _ in range(rounds):
        for i, fn in enumerate(fns):
            t0 = time.perf_counter()
            for _ in range(n):
                fn()
            best[i] = min(best[i], (time.perf_counter() - t0) / n)
    return best


def bench_sensor() -> None:
    rng = np.random.default_rng(0)
    for names in (["serial_ee"], ["platform", "base"], ["serial_ee", "platform", "base"]):
        for refine in (False, True):
            sensor = CTrackSensor([default_target(n) for n in names], CameraConfig(refine=refine))
            poses = {n: POSES[n] for n in names}
            points = sum(sensor.targets[n].size for n in names)
            dt, ref = best_per_call(
                [
                    lambda s=sensor, p=poses: s.measure(p, rng),
                    lambda s=sensor, p=poses: reference_measure(s, p, rng),
                ],
                100,
            )
            label = "DLT + Gauss-Newton" if refine else "DLT only"
            print(
                f"sensor frame, {'+'.join(names):26s} {points:2d} reflectors, {label:18s}: "
                f"{dt * 1e3:.3f} ms (per target: {ref * 1e3:.3f} ms, {ref / dt:.1f}x)"
            )


def bench_sensor_unit() -> None:
    """The unit as a scenario steps it (set inputs, do_step, get outputs), per 1 ms simulated."""
    for names in (["serial_ee"], ["platform", "base"]):
        unit = PhotogrammetryUnit("camera", targets=names)
        unit.setup({}, 0)
        inputs = {f"{n}_true": POSES[n] for n in names}

        def step(u=unit, i=inputs):
            u.set_inputs(i)
            u.do_step(0, PERIOD_NS)
            u.get_outputs()

        (dt,) = best_per_call([step], 100)
        print(
            f"PhotogrammetryUnit {'+'.join(names):17s}: {dt * 1e3:.3f} ms per 29 Hz frame, "
            f"{dt / (PERIOD_NS * 1e-6) * 1e6:.1f} us per 1 ms simulated"
        )


def bench_akf() -> None:
    for window in (15, 20, 30):
        t0 = time.perf_counter()
        step = make_akf(window=window)
        build = time.perf_counter() - t0
        p = step.default_parameters()
        xi = np.array(step.initial_state)
        u = np.array([1.0, 0.1, 0.9, 0.2, 0.0, -0.1, 1.0])
        _, xi = step.evaluate(u, xi, p)
        dt = per_call(lambda s=step, x=xi, u=u, p=p: s.evaluate(u, x, p), 2000)
        print(
            f"AKF N = {window:2d}: state {step.n_x:4d}, build {build * 1e3:.1f} ms, "
            f"StepFunction.evaluate {dt * 1e6:.1f} us"
        )


def bench_akf_fmu() -> None:
    """The AKF FMU in the master: a 29 Hz pose source -> akf, 2000 samples (the source and
    the FMU instantiation are included in the time)."""
    from cosim.execution import Execution
    from cosim.system import SystemStructure
    from cosim.units.fmu import FmuUnit
    from cosim.units.signals import Sinusoid
    from fmus.build import build_fmu

    period = 34_483_000
    for window in (20, 80):
        path = build_fmu(make_akf(window=window), 2)
        system = SystemStructure()
        system.add(Sinusoid("pose", size=6), period)
        system.add(
            FmuUnit("akf", path, feedthrough=True), period, initial_inputs={"valid": np.ones(1)}
        )
        system.connect("pose", "y", "akf", "z")
        n = 2000
        best = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            Execution(system, 0, n * period).run()
            best = min(best, time.perf_counter() - t0)
        print(f"AKF FMU N = {window:2d} in the master: {best / n * 1e6:.1f} us per 29 Hz step")


if __name__ == "__main__":
    bench_sensor()
    bench_sensor_unit()
    bench_akf()
    bench_akf_fmu()
