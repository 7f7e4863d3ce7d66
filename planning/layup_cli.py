"""`cosim plan layup`: both robots' trajectories for Test 1 (leader-follower, eqs. 4.21-4.24)
or Test 2 (the baseline of [14]) as CSV tables a scenario's `table` units play, and a plot.

The cell, the plan and its defaults are the cooperative scenario's (`planning.cooperative`:
CELL_BASE, END_TURN, LAMBDA, the 5 ms grid), so with the defaults the tables hold exactly the
branch-2 motion that the scenario's `layup_reference` units play after the trigger.

serial.csv: `time,q[1],...,q[6]` (rad); parallel.csv: `time,X[1],...,X[6],theta[1],...,
theta[6]` (platform pose in the base frame, m and Z-Y-X Euler angles, and crank angles, rad).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np


def add_layup_parser(what) -> None:
    p = what.add_parser(
        "layup",
        help="both robots' trajectories along branch 2: leader-follower or baseline (CSV + PNG)",
        description="Test 1: the time-jerk optimal serial plan and the parallel robot's follower "
        "trajectory (eqs. 4.21-4.24). Test 2: the baseline of [14], a Cartesian path at 30 mm/s "
        "with the mandrel's offset motion started when joint 5 reaches 119 deg. Writes "
        "serial.csv, parallel.csv and layup.png.",
        epilog="examples:\n  cosim plan layup --test 1 -o results/layup1\n"
        "  cosim plan layup --test 2 -o results/layup2",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--test", type=int, choices=(1, 2), default=1, help="1 or 2 (default 1)")
    p.add_argument(
        "--lambda",
        dest="lam",
        type=float,
        default=None,
        help="Test 1 weight of eq. 4.2 (default: the scenario's, 0.08)",
    )
    p.add_argument(
        "--end-turn",
        type=float,
        default=None,
        help="mandrel turn about B (Test 1) / offset turn (Test 2), deg "
        "(default: the scenario's, 8)",
    )
    p.add_argument("--dt", type=float, default=0.005, help="waypoint period, s (0.005)")
    p.add_argument("-o", "--output", type=Path, default=Path("results/layup"), help="folder")
    p.set_defaults(plan_handler=run_layup)


def _write(path: Path, header: list[str], columns: list[np.ndarray]) -> Path:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows([repr(float(v)) for v in row] for row in np.column_stack(columns))
    return path


def run_layup(args: argparse.Namespace) -> int:
    from planning.cooperative import END_TURN, LAMBDA, branch2
    from planning.errors import PlanningError
    from planning.paths_plot import plot_layup

    if not args.dt > 0:
        raise PlanningError(f"--dt must be > 0, got {args.dt}")
    lam = LAMBDA if args.lam is None else args.lam
    turn = END_TURN if args.end_turn is None else np.radians(args.end_turn)
    plan = "leader_follower" if args.test == 1 else "baseline"
    b = branch2(plan, end_turn=turn, dt=args.dt, lam=lam)
    t, q, platform, cranks, note = b.t, b.q, b.platform, b.cranks, b.note
    out = args.output
    out.mkdir(parents=True, exist_ok=True)
    joints = [f"q[{j}]" for j in range(1, 7)]
    serial = _write(out / "serial.csv", ["time", *joints], [t, q])
    head = ["time"] + [f"X[{j}]" for j in range(1, 7)] + [f"theta[{j}]" for j in range(1, 7)]
    parallel = _write(out / "parallel.csv", head, [t, platform, cranks])
    png = plot_layup(out / "layup.png", t, q, platform, cranks, note)
    print(note)
    print(
        f"joint 5 peak {np.degrees(np.abs(q[:, 4]).max()):.2f} deg; crank peak "
        f"{np.abs(cranks).max():.4f} rad; platform moved up to "
        f"{np.abs(platform[:, :3] - platform[0, :3]).max() * 1e3:.2f} mm"
    )
    print(f"serial: {serial}\nparallel: {parallel}\nplot: {png}")
    return 0
