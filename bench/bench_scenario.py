"""Real-time factor of a scenario, and where its time goes.

    .venv/bin/python bench/bench_scenario.py [SCENARIO] [--variant NAME] [--seconds 5]

Runs the scenario (default scenarios/serial_smc.yaml; for a comparison, one variant) through
the master, recording to a temporary folder exactly as `cosim run` does, and prints the
real-time factor (targets: serial_smc >= 20x, pbvs_case2 >= 10x, on one core), then the cost
per base step of each unit's calls and of the master itself, measured in the same process,
and beside them their floors measured in the same run (bench/floors.py): each Exudyn plant's
solver alone, each FMU's raw fmi2DoStep, the master on the same structure with units that do
nothing. Setup (Exudyn model, FMU instantiation) is not timed. Pin it to one core
(`taskset -c 0`) and read a loaded machine's numbers as such.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np
from floors import Replay, exudyn_floor_us, fmu_floor_us, master_floor_us

from cosim.algorithms import native_runs
from cosim.execution import Execution
from cosim.observers.recorder import CsvRecorder
from cosim.scenario.apply import plan_scenario
from cosim.time import to_ns

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "serial_smc.yaml"


def load(path: Path, variant: str | None):
    plan = plan_scenario(path)
    if variant is not None:
        return plan.variants[variant]
    if plan.variants:
        return next(iter(plan.variants.values()))
    return plan


def timed_run(
    path: Path,
    variant: str | None,
    seconds: float,
    instrument: bool,
    steps: dict[str, Replay] | None = None,
) -> tuple[float, Counter]:
    """Wall time of the stepping loop (setup excluded) and, if asked, per-call totals; with
    `steps`, also each unit's steps and inputs (bench/floors.py replays them)."""
    plan = load(path, variant)
    totals: Counter = Counter()
    if instrument:
        for name, entry in plan.system.units.items():
            for method in ("set_inputs", "do_step", "get_outputs"):
                original = getattr(entry.unit, method)

                def wrapped(*a, _f=original, _k=f"{name}.{method}"):
                    t0 = time.perf_counter()
                    out = _f(*a)
                    totals[_k] += time.perf_counter() - t0
                    return out

                setattr(entry.unit, method, wrapped)
        _instrument_kernel(totals)
    for name, entry in plan.system.units.items():
        if steps is not None:
            _log_steps(entry.unit, steps.setdefault(name, []))
    with tempfile.TemporaryDirectory() as tmp:
        recorder = CsvRecorder(Path(tmp) / "ts.csv", plan.record, plan.record_period_ns)
        marks: list[float] = []
        execution = Execution(
            plan.system,
            0,
            to_ns(seconds),
            [recorder],
            on_instant=lambda t: marks or marks.append(time.perf_counter()),
        )
        execution.run()
        wall = time.perf_counter() - marks[0]
    return wall, totals


def _instrument_kernel(totals: Counter) -> None:
    """Time the native kernel's steps too (cosim.algorithms.native_runs): the FMU units it
    steps make no Python set_inputs/do_step/get_outputs calls."""
    step = native_runs.NativeRun.step
    if getattr(step, "_timed", False):
        return

    def timed(run, t_ns):
        t0 = time.perf_counter()
        out = step(run, t_ns)
        key = "+".join(s.name for s in run.slots) + " (native kernel)"
        totals[key] += time.perf_counter() - t0
        return out

    timed._timed = True  # type: ignore[attr-defined]
    native_runs.NativeRun.step = timed  # type: ignore[method-assign]


def _log_steps(unit, log: Replay) -> None:
    """Append (t_ns, dt_ns, inputs set since the last step) to `log` at each do_step."""
    pending: dict[str, np.ndarray] = {}
    set_inputs, do_step = unit.set_inputs, unit.do_step

    def logged_set_inputs(values) -> None:
        pending.update({k: np.array(v, copy=True) for k, v in values.items()})
        set_inputs(values)

    def logged_do_step(t_ns: int, dt_ns: int) -> None:
        log.append((t_ns, dt_ns, dict(pending)))
        pending.clear()
        do_step(t_ns, dt_ns)

    unit.set_inputs, unit.do_step = logged_set_inputs, logged_do_step


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("scenario", type=Path, nargs="?", default=SCENARIO)
    ap.add_argument("--variant", help="variant of a comparison scenario (default: the first)")
    ap.add_argument("--seconds", type=float, default=5.0, help="simulated seconds per run")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    run = (args.scenario, args.variant, args.seconds)
    walls = [timed_run(*run, False)[0] for _ in range(args.repeat)]
    best = min(walls)
    plan = load(args.scenario, args.variant)
    step_s = plan.scenario.time.step / 1e9
    steps = round(args.seconds / step_s)
    label = plan.scenario.name + (f" [{args.variant}]" if args.variant else "")
    print(f"{label}: {args.seconds:g} s simulated, best of {args.repeat}: {best:.3f} s wall")
    print(f"  real-time factor {args.seconds / best:.1f}x")
    print(f"  {best / steps * 1e6:.1f} us per {step_s * 1e3:g} ms base step (all units + master)")
    wall, totals = timed_run(*run, True)
    print(f"per {step_s * 1e3:g} ms base step, instrumented run (us):")
    for key, total in totals.most_common():
        print(f"  {key:28s} {total / steps * 1e6:7.1f}")
    units = sum(totals.values())
    print(f"  {'master + recorder (rest)':28s} {(wall - units) / steps * 1e6:7.1f}")
    floor_steps = min(steps, 2000)
    steps_of: dict[str, Replay] = {}  # the floors' replays, from a run of their own
    timed_run(args.scenario, args.variant, floor_steps * step_s, False, steps_of)
    print_floors(args.scenario, args.variant, floor_steps, args.repeat, steps_of)


def print_floors(
    path: Path, variant: str | None, steps: int, repeat: int, steps_of: dict[str, Replay]
) -> None:
    """The floors of the figures above, on a fresh copy of the plan (bench/floors.py)."""
    plan = load(path, variant)
    base = plan.scenario.time.step
    execution = Execution(plan.system, 0, 10**15)
    execution.start()
    print(f"floors, same run (us per step of the unit; master per {base / 1e6:g} ms base step):")
    try:
        for name, e in plan.system.units.items():
            n = max(1, steps * base // e.period_ns)
            plant = exudyn_floor_us(e.unit, steps_of.get(name, [])[:n], repeat)
            if plant is not None:
                print(f"  {name + ' Exudyn solver alone':28s} {plant:7.1f}")
            fmu = fmu_floor_us(e.unit, n, e.period_ns / 1e9, repeat)
            if fmu is not None:
                print(f"  {name + ' fmi2DoStep alone':28s} {fmu:7.1f}")
    finally:
        execution.close()
    master = master_floor_us(plan.system, steps, base, repeat)
    print(f"  {'master, units doing nothing':28s} {master:7.1f}")


if __name__ == "__main__":
    main()
