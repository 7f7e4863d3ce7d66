"""`cosim plan`: joint trajectories (eq. 4.2) and fiber paths, from the command line.

`add_parser(subparsers)` adds the verb to the `cosim` parser; `run(args)` handles it. Bad input
raises PlanningError (a CosimError): the `cosim` front end prints its one-line message and
exits with 1.
"""

from __future__ import annotations

import argparse
import ast
import math
import operator
from pathlib import Path

import numpy as np

from planning.errors import PlanningError

EXAMPLES = """examples:
  cosim plan joint --q0 0 0 0 0 0 0 --qf=pi/6,pi/6,-pi/3,-pi/6,pi/4,pi/6 --lambda 0.3
  cosim plan joint --deg --q0 -55 55 -40 -0.7 95 -13 --qf -45 35 -50 -0.7 95 -13 --lambda 0.08
  cosim plan joint --q0 0 0 0 0 0 0 --qf=pi/6,pi/6,-pi/3,-pi/6,pi/4,pi/6 --min-time
  cosim plan paths --branches 1 2 --curves 3 --delta 0.005 -o results/paths
  cosim plan layup --test 1 -o results/layup1
  cosim plan cell results/cooperative_layup --gif
"""

_OPS = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
}


def angle(text: str) -> float:
    """A number or a simple expression of pi: '0.5', 'pi/6', '-2*pi/3'."""

    def ev(node: ast.AST) -> float:
        if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
            return float(node.value)
        if isinstance(node, ast.Name) and node.id == "pi":
            return math.pi
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.left), ev(node.right))
        raise ValueError(text)

    try:
        return ev(ast.parse(text.strip(), mode="eval").body)
    except (SyntaxError, ValueError, ZeroDivisionError):
        raise argparse.ArgumentTypeError(
            f"not an angle: {text!r} (a number or an expression like pi/6)"
        ) from None


def joint_vector(option: str, tokens: list[str]) -> np.ndarray:
    """Six angles from tokens separated by spaces and/or commas."""
    parts = [p for tok in tokens for p in tok.split(",") if p.strip()]
    if len(parts) != 6:
        raise PlanningError(f"{option} needs 6 joint angles, got {len(parts)}: {parts}")
    try:
        return np.array([angle(p) for p in parts])
    except argparse.ArgumentTypeError as e:
        raise PlanningError(f"{option}: {e}") from None


def add_parser(subparsers) -> None:
    """Add `plan joint` and `plan paths` to the `cosim` sub-command parsers."""
    p = subparsers.add_parser(
        "plan",
        help="plan joint trajectories (time-jerk optimal), fiber paths and layups",
        description="Trajectory planning: time-jerk optimal joint plans of the serial robot "
        "(thesis eqs. 4.2-4.20) and 0-degree fiber paths on the Y mandrel.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    what = p.add_subparsers(dest="what", metavar="WHAT")
    what.required = True
    j = what.add_parser(
        "joint",
        help="time-jerk optimal joint trajectory (eq. 4.2)",
        description="Plan a rest-to-rest joint trajectory of the M-20iA minimising "
        "lambda t_f + (1 - lambda) int jerk^T R jerk dt under velocity, acceleration, jerk, "
        "torque and torque-rate limits, checked at >= 1000 points between knots. Writes "
        "plan.csv (the `table` unit kind plays it) and plan.png.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    for name, what_ in (("--q0", "start"), ("--qf", "goal")):
        j.add_argument(
            name,
            nargs="+",
            required=True,
            metavar="Q",
            help=f"{what_}: 6 joint angles (rad), spaces or commas; write {name}=... when the "
            "first one is an expression with a minus sign (-pi/3)",
        )
    j.add_argument("--deg", action="store_true", help="--q0 and --qf are in degrees")
    j.add_argument("--lambda", dest="lam", type=float, default=0.3, help="weight of t_f (0, 1)")
    j.add_argument("--knots", type=int, default=10, help="knots per segment, N + 1 (10)")
    j.add_argument("--segments", type=int, default=1, help="polynomial segments (1)")
    j.add_argument(
        "--min-time",
        action="store_true",
        help="near-minimum-time plan: lambda 0.99 on 8 segments of 6 knots (unless given)",
    )
    j.add_argument("--dt", type=float, default=1e-3, help="CSV sample period, s (0.001)")
    j.add_argument("-o", "--output", type=Path, default=Path("results/plan"), help="folder")
    j.set_defaults(plan_handler=run_joint)
    from planning.paths_cli import add_paths_parser

    add_paths_parser(what)
    from planning.layup_cli import add_layup_parser

    add_layup_parser(what)
    from planning.cell_cli import add_cell_parser

    add_cell_parser(what)


def run(args: argparse.Namespace) -> int:
    """Handler of `cosim plan ...`."""
    return args.plan_handler(args)


def run_joint(args: argparse.Namespace) -> int:
    from planning.joint_planner import JointPlanner
    from planning.limits import JointLimits
    from planning.plots import plot_plan
    from planning.trajectory import write_csv

    q0, qf = joint_vector("--q0", args.q0), joint_vector("--qf", args.qf)
    if args.deg:
        q0, qf = np.radians(q0), np.radians(qf)
    if not args.dt > 0:
        raise PlanningError(f"--dt must be > 0, got {args.dt}")
    limits = JointLimits.from_robot()
    lam, r = args.lam, None
    segments, knots = args.segments, args.knots
    if args.min_time:
        lam = 0.99 if args.lam == 0.3 else args.lam
        segments = 8 if args.segments == 1 else args.segments
        knots = 6 if args.knots == 10 else args.knots
        r = 1.0 / limits.array("jerk_max") ** 2
    planner = JointPlanner(limits, knots=knots, segments=segments)
    result = planner.plan(q0, qf, lam, r=r)
    check = result.check
    t = np.arange(0.0, result.t_f, args.dt)
    samples = result.trajectory.sample(np.append(t, result.t_f) if t[-1] < result.t_f else t)
    torques = planner.model.torques(samples.q, samples.qd, samples.qdd)
    out = args.output
    csv_path = write_csv(out / "plan.csv", samples, torques)
    mode = "near-minimum-time" if args.min_time else "time-jerk optimal"
    title = f"{mode}: lambda = {lam:g}, {segments} x {knots} knots, t_f = {result.t_f:.4f} s"
    png = plot_plan(out / "plan.png", check, limits, title)
    print(f"t_f = {result.t_f:.4f} s  ({mode}, lambda = {lam:g}, {segments} x {knots} knots)")
    print(
        f"IPOPT: {result.iterations} iterations, {result.solve_time * 1e3:.1f} ms "
        f"({result.rounds} round(s), {result.status})"
    )
    print(f"dense check: {'all limits hold' if check.holds() else 'VIOLATED'}; {check.summary()}")
    print(f"trajectory: {csv_path}  ({len(samples.t)} rows, dt = {args.dt:g} s)")
    print(f"plot: {png}")
    return 0
