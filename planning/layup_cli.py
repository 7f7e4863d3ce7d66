"""`cosim plan layup`: both robots' trajectories for Test 1 (leader-follower, eqs. 4.21-4.24)
or Test 2 (the baseline of [14]) as CSV tables a scenario's `table` units play, and a plot.

serial.csv: `time,q[1],...,q[6]` (rad); parallel.csv: `time,X[1],...,X[6],theta[1],...,
theta[6]` (platform pose in the base frame, m and Z-Y-X Euler angles, and crank angles, rad).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

#: the layout on which a Cartesian path drives joint 5 through 119 deg (see planning.baseline)
TEST2_BASE = (0.6, -0.4, 0.4, np.pi, 0.0, 0.0)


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
    p.add_argument("--lambda", dest="lam", type=float, default=0.08, help="Test 1 (0.08)")
    p.add_argument("--end-turn", type=float, default=12.0, help="Test 1 mandrel turn, deg (12)")
    p.add_argument("--dt", type=float, default=0.01, help="waypoint period, s (0.01)")
    p.add_argument("-o", "--output", type=Path, default=Path("results/layup"), help="folder")
    p.set_defaults(plan_handler=run_layup)


def _write(path: Path, header: list[str], columns: list[np.ndarray]) -> Path:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows([repr(float(v)) for v in row] for row in np.column_stack(columns))
    return path


def run_layup(args: argparse.Namespace) -> int:
    from planning.baseline import baseline
    from planning.errors import PlanningError
    from planning.leader_follower import CellLayout, leader_follower
    from planning.paths_plot import plot_layup

    if not args.dt > 0:
        raise PlanningError(f"--dt must be > 0, got {args.dt}")
    layout = CellLayout(parallel_base=TEST2_BASE)
    if args.test == 1:
        probe = leader_follower(layout, args.lam, waypoints=2, end_turn=np.radians(args.end_turn))
        n = int(np.ceil(probe.plan.t_f / args.dt)) + 1
        lf = leader_follower(layout, args.lam, waypoints=n, end_turn=np.radians(args.end_turn))
        t, q, platform, cranks = lf.t, lf.q, lf.platform, lf.cranks
        note = (
            f"Test 1: t_f = {lf.plan.t_f:.4f} s, IPOPT {lf.plan.iterations} iterations, "
            f"{lf.plan.solve_time * 1e3:.1f} ms; all serial limits hold: {lf.plan.check.holds()}"
        )
    else:
        b = baseline(layout, dt=args.dt)
        t, q, platform, cranks = b.t, b.q, b.platform, b.cranks
        trig = "never" if b.t_trigger is None else f"at t = {b.t_trigger:.2f} s"
        note = f"Test 2: {t[-1]:.2f} s at 30 mm/s; offset motion triggered {trig}"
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
