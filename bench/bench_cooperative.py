"""Real-time factor of the cooperative layup (scenarios/cooperative_layup.yaml; target >= 5x on
one core) and the cost of each of its 14 units per 1 ms base step.

    taskset -c 0 .venv/bin/python bench/bench_cooperative.py [--seconds 13.5] [--repeat 3]

One process, recording as `cosim run` does; the setup (planning the references, Exudyn models,
FMU instantiation) is not timed. The stepping loop and the per-unit accounting are those of
bench/bench_scenario.py, run on this scenario.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_scenario import timed_run  # noqa: E402

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "cooperative_layup.yaml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--seconds", type=float, default=13.5, help="simulated seconds (13.5: all)")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    walls = [timed_run(SCENARIO, None, args.seconds, False)[0] for _ in range(args.repeat)]
    best, steps = min(walls), round(args.seconds / 1e-3)
    print(f"cooperative_layup: {args.seconds:g} s simulated, best of {args.repeat}: {best:.2f} s")
    print(f"  real-time factor {args.seconds / best:.2f}x (target 5x)")
    wall, totals = timed_run(SCENARIO, None, args.seconds, True)
    print("per 1 ms base step, instrumented run (us):")
    for key, total in totals.most_common(12):
        print(f"  {key:28s} {total / steps * 1e6:7.1f}")
    print(f"  {'master + recorder (rest)':28s} {(wall - sum(totals.values())) / steps * 1e6:7.1f}")


if __name__ == "__main__":
    main()
