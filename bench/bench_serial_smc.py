"""Real-time factor of the main scenario, and where its time goes.

    .venv/bin/python bench/bench_serial_smc.py [--seconds 5] [--repeat 3]

Runs scenarios/serial_smc.yaml through the master (recording to a temporary folder exactly as
`cosim run` does) and prints the real-time factor (target >= 20x on one core), then the cost
per 1 ms step of each unit's calls and of the master itself, measured in the same process.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections import Counter
from pathlib import Path

from cosim.execution import Execution
from cosim.observers.recorder import CsvRecorder
from cosim.scenario.apply import plan_scenario
from cosim.time import to_ns

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "serial_smc.yaml"


def timed_run(seconds: float, instrument: bool) -> tuple[float, Counter]:
    """Wall time of the stepping loop (setup excluded) and, if asked, per-call totals."""
    plan = plan_scenario(SCENARIO)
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--seconds", type=float, default=5.0, help="simulated seconds per run")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    walls = [timed_run(args.seconds, False)[0] for _ in range(args.repeat)]
    best = min(walls)
    steps = round(args.seconds * 1000)
    print(f"serial_smc: {args.seconds:g} s simulated, best of {args.repeat}: {best:.3f} s wall")
    print(f"  real-time factor {args.seconds / best:.1f}x  (target >= 20x)")
    print(f"  {best / steps * 1e6:.1f} us per 1 ms step (all units + master + recording)")
    wall, totals = timed_run(args.seconds, True)
    print("per 1 ms step, instrumented run (us):")
    for key, total in totals.most_common():
        print(f"  {key:28s} {total / steps * 1e6:7.1f}")
    units = sum(totals.values())
    print(f"  {'master + recorder (rest)':28s} {(wall - units) / steps * 1e6:7.1f}")


if __name__ == "__main__":
    main()
