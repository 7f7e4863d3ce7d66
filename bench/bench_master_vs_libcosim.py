"""Our master against libcosim on the same FMU-only system, measured in the same run.

    .venv/bin/python bench/bench_master_vs_libcosim.py [--units 10] [--steps 10000] [--repeat 3]

System: a chain of N PID controller FMUs (FMI 2.0, 6 channels each, the registry's `pid`),
pid_i.u -> pid_{i+1}.r, stepped at 1 ms. Both masters load the same .fmu files; neither
records. libcosim's fixed-step algorithm is Jacobi (every unit reads the values of the previous
step), so our connections are declared `delay` here to compute the same thing; the script checks
that both end with identical outputs. Prints the best wall time of each and the ratio
ours / libcosim (target <= 1.0), ours stepped by the native FMU kernel (cosim.units.fmu_kernel)
and, beside it, by the Python path of every unit (`GaussSeidel(native=False)`). Times include
instantiation and initialisation on both sides. Beside them, the floors measured in the same
run (bench/floors.py): the FMU's raw fmi2DoStep and our master on the same chain with units
that do nothing. Pin it to one core (`taskset -c 0`); on a loaded machine the ratio moves, the
floors less.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from floors import fmu_floor_us, master_floor_us
from fmpy import read_model_description

from controllers.pid import make_pid
from cosim.algorithms.gauss_seidel import GaussSeidel
from cosim.execution import Execution
from cosim.system import SystemStructure
from cosim.units.fmu import FmuUnit
from fmus.build import build_fmu

DT_NS = 1_000_000


def chain_fmu():
    return build_fmu(make_pid(6, kp=0.5, ki=0.1), 2)


def chain(path, n_units: int) -> SystemStructure:
    system = SystemStructure()
    units = [FmuUnit(f"pid{i}", path, feedthrough=True) for i in range(n_units)]
    for i, unit in enumerate(units):
        system.add(unit, DT_NS, initial_inputs={"r": np.ones(6)} if i == 0 else {})
    for i in range(n_units - 1):
        system.connect(f"pid{i}", "u", f"pid{i + 1}", "r", delay=True)
    return system


def run_ours(path, n_units: int, steps: int, native: bool = True) -> tuple[float, np.ndarray]:
    system = chain(path, n_units)
    # our master also evaluates feedthrough units AT the stop: `steps` doSteps end at
    # (steps - 1) ms, the last one libcosim's simulate_until(steps ms) makes
    algorithm = GaussSeidel(native=native)
    execution = Execution(system, 0, (steps - 1) * DT_NS, algorithm=algorithm)
    t0 = time.perf_counter()
    execution.run()
    wall = time.perf_counter() - t0
    return wall, execution.value(f"pid{n_units - 1}", "u")


def run_libcosim(path, n_units: int, steps: int) -> tuple[float, np.ndarray]:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    u_vr = [vr[f"u[{k}]"] for k in range(1, 7)]
    r_vr = [vr[f"r[{k}]"] for k in range(1, 7)]
    execution = CosimExecution.from_step_size(DT_NS)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    t0 = time.perf_counter()
    index = [
        execution.add_local_slave(CosimLocalSlave(str(path), f"pid{i}")) for i in range(n_units)
    ]
    for k in range(6):
        execution.real_initial_value(index[0], r_vr[k], 1.0)
    for i in range(n_units - 1):
        for k in range(6):
            execution.connect_real_variables(index[i], u_vr[k], index[i + 1], r_vr[k])
    if not execution.simulate_until(steps * DT_NS):
        raise RuntimeError("libcosim simulation failed")
    wall = time.perf_counter() - t0
    last = np.array(observer.last_real_values(index[-1], u_vr))
    return wall, last


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--units", type=int, default=10)
    ap.add_argument("--steps", type=int, default=10_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    path = chain_fmu()
    ours, python, theirs = [], [], []
    for _ in range(args.repeat):  # interleaved, so load changes hit all three
        w, y_ours = run_ours(path, args.units, args.steps)
        ours.append(w)
        w, y_py = run_ours(path, args.units, args.steps, native=False)
        python.append(w)
        w, y_lib = run_libcosim(path, args.units, args.steps)
        theirs.append(w)
    unit_steps = args.units * args.steps
    n, steps, rep = args.units, args.steps, args.repeat
    print(f"chain of {n} PID FMUs (FMI 2.0), {steps} steps of 1 ms, best of {rep}")
    rows = (
        ("afp-cosim master (native kernel)", ours),
        ("afp-cosim master (Python path)  ", python),
        ("libcosim                        ", theirs),
    )
    for label, times in rows:
        per = min(times) / unit_steps * 1e6
        print(f"  {label} : {min(times):.3f} s  ({per:.2f} us per unit step)")
    print(f"  ratio ours / libcosim = {min(ours) / min(theirs):.2f}  (target <= 1.0)")
    same = bool(np.array_equal(y_ours, y_lib) and np.array_equal(y_ours, y_py))
    print(f"  final outputs identical: {same}  (ours {y_ours[0]:.17g}, libcosim {y_lib[0]:.17g})")
    system = chain(path, 1)
    execution = Execution(system, 0, 10**15)
    execution.start()
    try:
        raw = fmu_floor_us(system.units["pid0"].unit, steps, DT_NS / 1e9, rep)
    finally:
        execution.close()
    master = master_floor_us(chain(path, n), steps, DT_NS, rep) / n
    print("floors, same run (us per unit step):")
    print(f"  fmi2DoStep alone            {raw:.2f}")
    print(f"  master, units doing nothing {master:.2f}")


if __name__ == "__main__":
    main()
