"""Per-step cost of FmuUnit (set inputs + do_step + get outputs) against the raw FMI doStep.

    .venv/bin/python bench/bench_fmu_unit.py [--steps N] [--repeat R]

For the test controller (tests/fmu_testlib.make_test_pi) exported as FMI 2.0 and 3.0, times
(best of R runs of N steps, microseconds per step):
  raw doStep       the ctypes fmi2DoStep / fmi3DoStep alone, no Python wrapper around it
  raw set+do+get   ctypes SetReal + DoStep + GetReal on preallocated arrays
  FmuUnit          set_inputs({'e': ...}) + do_step + get_outputs() (dict of fresh arrays)
  native kernel    the input written into the FMU's input array + one call of the C stepping
                   kernel (cosim.units.fmu_kernel: SetReal, DoStep, GetReal in C)
  fmpy high-level  FMU2Slave/FMU3Slave setReal/doStep/getReal with Python lists
and, for scale, one CasADi evaluation of the same step function in Python.
"""

from __future__ import annotations

import argparse
import sys
import time
from ctypes import c_double, c_uint
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from fmu_testlib import make_test_pi  # noqa: E402

from cosim.units import fmu_kernel  # noqa: E402
from cosim.units.fmu import FmuUnit  # noqa: E402
from fmus.build import build_fmu  # noqa: E402

DT_NS = 1_000_000


def best_us(fn, steps: int, repeat: int) -> float:
    """Best time per call of fn(k) over `repeat` runs of `steps` calls, in microseconds."""
    best = float("inf")
    for r in range(repeat):
        k0 = r * steps
        t0 = time.perf_counter()
        for k in range(k0, k0 + steps):
            fn(k)
        best = min(best, (time.perf_counter() - t0) / steps)
    return best * 1e6


def bench_version(version: int, steps: int, repeat: int) -> dict[str, float]:
    step = make_test_pi()
    path = build_fmu(step, version)
    e = np.array([0.01, -0.02])
    out: dict[str, float] = {}

    unit = FmuUnit("bench", path, feedthrough=True)
    unit.setup({}, 0)
    unit.start()
    api = unit._api  # the thin FMI layer the unit itself uses
    raw_do = api.function(f"fmi{version}DoStep")
    c = api.c
    if version == 2:
        out["raw doStep"] = best_us(lambda k: raw_do(c, k * 1e-3, 1e-3, 0), steps, repeat)
    else:
        refs = api._refs
        out["raw doStep"] = best_us(
            lambda k: raw_do(c, k * 1e-3, 1e-3, False, *refs), steps, repeat
        )
    unit.end()

    unit = FmuUnit("bench", path, feedthrough=True)
    unit.setup({}, 0)
    unit.start()
    api = unit._api
    vr_u, vr_y = (c_uint * 2)(0, 1), (c_uint * 2)(2, 3)
    val_u, val_y = (c_double * 2)(*e), (c_double * 2)()

    real = "Real" if version == 2 else "Float64"

    def raw_cycle(k: int) -> None:
        api.set(real, vr_u, 2, val_u, 2)
        api.do_step(k * 1e-3, 1e-3)
        api.get(real, vr_y, 2, val_y, 2)

    out["raw set+do+get (choke point)"] = best_us(raw_cycle, steps, repeat)
    unit.end()

    unit = FmuUnit("bench", path, feedthrough=True)
    unit.setup({}, 0)
    unit.start()
    inputs = {"e": e}

    def unit_cycle(k: int) -> None:
        unit.set_inputs(inputs)
        unit.do_step(k * DT_NS, DT_NS)
        unit.get_outputs()

    out["FmuUnit set+do+get"] = best_us(unit_cycle, steps, repeat)
    unit.end()

    lib = fmu_kernel.load()
    if lib is not None:
        unit = FmuUnit("bench", path, feedthrough=True)
        unit.setup({}, 0)
        unit.start()
        native = fmu_kernel.KernelUnit(unit)
        native.set_copies([], True)
        kernel = fmu_kernel.Kernel(lib, [native], 1e-3)
        flat, where = native.inputs["e"]
        view = flat[where]

        def kernel_cycle(k: int) -> None:
            view[...] = e  # what the scheduler does for an input from a Python unit
            kernel.args.t = k * 1e-3
            kernel.step()

        out["native kernel set+do+get"] = best_us(kernel_cycle, steps, repeat)
        unit.end()

    out["fmpy high-level set+do+get"] = _fmpy_high_level(path, version, steps, repeat)
    p, xi = step.default_parameters(), np.zeros(2)
    out["CasADi evaluate (Python)"] = best_us(lambda k: step.evaluate(e, xi, p), steps, repeat)
    return out


def _fmpy_high_level(path: Path, version: int, steps: int, repeat: int) -> float:
    import shutil
    import tempfile

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(path))
    unzip = tempfile.mkdtemp()
    extract(str(path), unzipdir=unzip)
    cls = FMU2Slave if version == 2 else FMU3Slave
    fmu = cls(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier)
    fmu.instantiate()
    if version == 2:
        fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    set_, get_ = (fmu.setReal, fmu.getReal) if version == 2 else (fmu.setFloat64, fmu.getFloat64)

    def cycle(k: int) -> None:
        set_([0, 1], [0.01, -0.02])
        fmu.doStep(k * 1e-3, 1e-3)
        get_([2, 3])

    try:
        return best_us(cycle, steps, repeat)
    finally:
        fmu.terminate()
        fmu.freeInstance()
        shutil.rmtree(unzip, ignore_errors=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    for version in (2, 3):
        print(f"FMI {version}.0, test controller, {args.steps} steps, best of {args.repeat}:")
        for label, us in bench_version(version, args.steps, args.repeat).items():
            print(f"  {label:32s} {us:8.2f} us/step")


if __name__ == "__main__":
    main()
