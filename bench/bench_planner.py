"""Time-jerk optimal planner: solve time for 10/20/40 knots cold and warm, and the near-minimum-
time plan against Ruckig (scaled until it holds every limit) and TOPP-RA on the thesis cases.

Run: taskset -c 0 python bench/bench_planner.py  (it also pins itself to CPU 0; best of N;
never used by tests). Ruckig and TOPP-RA are bench-only: `pip install ruckig toppra`; without
them their rows are skipped. Targets: 10 knots <= 50 ms, 40 knots <= 1 s warm.

Cold = from the quintic guess; warm = a re-plan to a goal moved by ~1-2 deg, started from the
previous solution's primal and dual values. Every t_f row is checked densely (2000 points) with
the full dynamics, torque rate included.
"""

from __future__ import annotations

import os
import time

import numpy as np

from planning.check import DenseCheck, check_samples
from planning.joint_planner import JointPlanner, near_minimum_time
from planning.limits import JointLimits
from planning.trajectory import Samples

CASES = {
    "simulation": (
        np.zeros(6),
        np.array([np.pi / 6, np.pi / 6, -np.pi / 3, -np.pi / 6, np.pi / 4, np.pi / 6]),
        0.3,
    ),
    "experiment": (
        np.radians([-55, 55, -40, -0.7, 95, -13]),
        np.radians([-45, 35, -50, -0.7, 95, -13]),
        0.08,
    ),
}
MOVE = np.radians([1.5, -1.0, 1.0, 0.5, -1.5, 1.0])


def bench_knots(knots: int, repeats: int) -> None:
    planner = JointPlanner(knots=knots)
    for name, (q0, qf, lam) in CASES.items():
        cold, warm_ = [], []
        for _ in range(repeats):
            first = planner.plan(q0, qf, lam)
            cold.append((first.solve_time, first.cpu_time))
            warm = planner.plan(q0, qf + MOVE, lam, warm=first)
            warm_.append((warm.solve_time, warm.cpu_time))
        (cw, cc), (ww, wc) = min(cold), min(warm_)
        print(
            f"{knots:3d} knots {name:10s}: t_f {first.t_f:7.4f} s | cold {cw * 1e3:7.1f} ms "
            f"(cpu {cc * 1e3:6.1f}), {first.iterations:2d} it | warm {ww * 1e3:7.1f} ms "
            f"(cpu {wc * 1e3:6.1f}), {warm.iterations:2d} it"
        )


def ruckig_samples(q0, qf, limits: JointLimits, n: int = 4000) -> tuple[float, Samples] | None:
    try:
        from ruckig import InputParameter, Result, Ruckig, Trajectory
    except ImportError:
        return None
    inp = InputParameter(6)
    inp.current_position, inp.target_position = list(q0), list(qf)
    inp.max_velocity = list(limits.array("qd_max"))
    inp.max_acceleration = list(limits.array("qdd_max"))
    inp.max_jerk = list(limits.array("jerk_max"))
    traj = Trajectory(6)
    if Ruckig(6).calculate(inp, traj) not in (Result.Working, Result.Finished):
        return None
    t = np.linspace(0.0, traj.duration, n)
    p, v, a = (np.array(x) for x in zip(*(traj.at_time(ti) for ti in t), strict=True))
    jerk = np.gradient(a, t, axis=0)  # piecewise-constant jerk; differences average the jumps
    return traj.duration, Samples(t, p, v, a, jerk)


def stretched(s: Samples, k: float) -> Samples:
    """The same path k times slower: t k, qd / k, qdd / k^2, jerk / k^3."""
    return Samples(s.t * k, s.q, s.qd / k, s.qdd / k**2, s.jerk / k**3)


def scale_until_feasible(s: Samples, planner: JointPlanner) -> tuple[float, DenseCheck]:
    """Smallest stretch k (bisection to 1e-4) at which every limit holds densely."""

    def ok(k: float) -> bool:
        return check_samples(stretched(s, k), planner.model, planner.limits).holds()

    lo, hi = 1.0, 1.0
    while not ok(hi):
        lo, hi = hi, hi * 1.5
    if hi == 1.0:
        return 1.0, check_samples(s, planner.model, planner.limits)
    while hi - lo > 1e-4:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
    return hi, check_samples(stretched(s, hi), planner.model, planner.limits)


def toppra_time(q0, qf, limits: JointLimits, planner: JointPlanner) -> float | None:
    """TOPP-RA on the straight joint-space line with velocity and torque limits (no jerk or
    torque-rate limit: a lower bound of what those limits allow)."""
    try:
        import toppra as ta
        import toppra.algorithm as algo
        import toppra.constraint as constraint
    except ImportError:
        return None
    path = ta.SplineInterpolator([0.0, 1.0], np.vstack([q0, qf]))
    vlim = np.column_stack([-limits.array("qd_max"), limits.array("qd_max")])
    tau_max = limits.array("tau_max")

    def inv_dyn(q, qd, qdd):
        return np.asarray(planner.model.tau(q, qd, qdd)).ravel()

    cons = [
        constraint.JointVelocityConstraint(vlim),
        constraint.JointTorqueConstraint(
            inv_dyn, np.column_stack([-tau_max, tau_max]), np.zeros(6)
        ),
    ]
    inst = algo.TOPPRA(
        cons, path, gridpoints=np.linspace(0, 1, 401), parametrizer="ParametrizeConstAccel"
    )
    jnt = inst.compute_trajectory()
    return None if jnt is None else float(jnt.duration)


def bench_min_time() -> None:
    planner = JointPlanner(knots=10)
    for name, (q0, qf, _) in CASES.items():
        t0 = time.perf_counter()
        res = near_minimum_time(q0, qf)
        wall = time.perf_counter() - t0
        print(
            f"{name:10s} near-minimum-time (8 x 6 knots): t_f {res.t_f:.4f} s, holds "
            f"{res.check.holds()}, {res.iterations} it, solve {res.solve_time:.2f} s "
            f"({wall:.2f} s with the NLP build), {res.rounds} rounds"
        )
        rk = ruckig_samples(q0, qf, planner.limits)
        if rk is None:
            print(f"{name:10s} Ruckig: not installed (pip install ruckig)")
        else:
            duration, s = rk
            k, check = scale_until_feasible(s, planner)
            worst = check.worst() if k == 1.0 else None
            print(
                f"{name:10s} Ruckig (per-joint v, a, j): {duration:.4f} s; scaled x{k:.4f} "
                f"until every limit holds: {duration * k:.4f} s"
                + (f" (already feasible, worst {worst[0]})" if worst else "")
            )
        tp = toppra_time(q0, qf, planner.limits, planner)
        if tp is None:
            print(f"{name:10s} TOPP-RA: not installed or failed (pip install toppra)")
        else:
            print(f"{name:10s} TOPP-RA (velocity + torque, no jerk limits): {tp:.4f} s")


def main() -> None:
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {0})  # the same as taskset -c 0
    for knots, repeats in ((10, 9), (20, 5), (40, 3)):
        bench_knots(knots, repeats)
    bench_min_time()


if __name__ == "__main__":
    main()
