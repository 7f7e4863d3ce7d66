"""Cost of one 1 ms step of the 6-RSS plant unit per model layout and solver option, where it
goes, and the accuracy each buys.

Run: python bench/bench_parallel_plant.py [--steps N]

Every variant runs the same smooth 6-axis motion in position mode (desired crank angles
precomputed by the IK, so the IK is timed apart) with the stage turning, through the unit's own
step path (set_inputs, do_step, get_outputs), timed in four parts: set_inputs, PID + joint-force
write, Exudyn solver (LockstepSolver.advance) and output read. The variants advance one step each
in turn in one process, so a machine shared with other work loads them alike, and the median
cost per step counts (robust to bursts of load). Reported per variant: microseconds per step,
the solver's share, the ratio to the old default (seven kinematic trees "split", EXUdense LU,
Newton tolerance 1e-10, a fresh Newton matrix every step; its Python path is the current one),
the real-time factor of the plant alone, Newton iterations and Jacobians per step, and the
accuracy against a fine reference (tree layout, Newton tolerance 1e-13, 8 substeps, fresh
matrices): largest pose deviation and largest rod-length error. Then the default (Newton matrix
kept across steps, LockstepConfig.reuse_jacobian) against the same layout with a fresh matrix
every step, and Exudyn's own timers split both variants' solver time.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import exudyn as exu
import numpy as np

from afp_cell.rss_geometry import RSSGeometry
from afp_cell.rss_kinematics import crank_tips, inverse_kinematics, platform_points
from plant_exudyn.parallel_robot import (
    DEFAULT_NEWTON_TOLERANCE,
    DEFAULT_REUSE_JACOBIAN,
    ParallelRobotUnit,
)

GEOM = RSSGeometry()
MS = 1_000_000
OLD_DEFAULT = "split, old settings (old default)"
FRESH = "rigid, fresh Jacobian every step"


@dataclass(frozen=True)
class Variant:
    label: str
    layout: str = "rigid"
    solver: str = "Newmark"
    tolerance: float = DEFAULT_NEWTON_TOLERANCE
    substeps: int = 1
    linear_solver: str = "EigenDense"
    reuse_jacobian: bool = DEFAULT_REUSE_JACOBIAN


VARIANTS = (
    Variant("rigid bodies (default)"),
    Variant(FRESH, reuse_jacobian=False),
    Variant(
        OLD_DEFAULT, layout="split", tolerance=1e-10, linear_solver="EXUdense", reuse_jacobian=False
    ),
    Variant("split, current solver settings", layout="split"),
    Variant("two trees", layout="two"),
    Variant("one multi-root tree", layout="single"),
    Variant("rigid, Newton tol 1e-10", tolerance=1e-10),
    Variant("rigid, Newton tol 1e-6", tolerance=1e-6),
    Variant("rigid, EXUdense LU", linear_solver="EXUdense"),
    Variant("rigid, generalized-alpha rho=1", solver="GeneralizedAlpha"),
    Variant("rigid, trapezoidal index-2", solver="TrapezoidalIndex2"),
    Variant("rigid, 2 substeps", substeps=2),
)
REFERENCE = Variant("reference", layout="split", tolerance=1e-13, substeps=8, reuse_jacobian=False)
TIMERS = ("totalJacobian", "factorization", "massMatrix", "ODE2RHS", "AERHS", "reactionForces")


def desired_pose(t: float) -> np.ndarray:
    ramp = min(1.0, t / 0.2)
    wave = np.array(
        [
            0.02 * np.sin(3 * t),
            0.015 * np.sin(2 * t),
            0.01 * np.sin(4 * t),
            0.05 * np.sin(2 * t),
            -0.04 * np.sin(3 * t),
            0.06 * np.sin(t),
        ]
    )
    return GEOM.home_pose() + ramp * wave


def commands(steps: int) -> tuple[np.ndarray, float]:
    """Desired crank angles per step, and the IK cost per call in microseconds."""
    t0 = time.perf_counter()
    theta = np.array([inverse_kinematics(GEOM, desired_pose(k * 1e-3)) for k in range(steps)])
    return theta, (time.perf_counter() - t0) / steps * 1e6


def make_unit(v: Variant) -> ParallelRobotUnit:
    unit = ParallelRobotUnit(
        "parallel",
        layout=v.layout,
        solver=v.solver,
        newton_tolerance=v.tolerance,
        substeps=v.substeps,
        reuse_jacobian=v.reuse_jacobian,
    )
    unit.setup({}, 0)
    unit.stepper.settings.linearSolver.solverType = getattr(exu.LinearSolverType, v.linear_solver)
    unit.start()
    return unit


class Runner:
    """One variant's unit, stepped through the unit's own step path in four timed parts."""

    def __init__(self, v: Variant):
        self.variant, self.unit = v, make_unit(v)
        self.parts: list[tuple[float, float, float, float]] = []
        self.outputs: list[dict] = []

    def step(self, k: int, theta_d: np.ndarray) -> None:
        unit, clock = self.unit, time.perf_counter
        substeps = unit.substeps
        t0 = clock()
        unit.set_inputs({"theta_d": theta_d, "stage_d": np.array([2.0 * k * 1e-3])})
        t1 = clock()
        unit._apply_forces(1e-3)  # do_step's parts, in its order
        t2 = clock()
        unit.stepper.advance((k + 1) * 1e-3, substeps, 1e-3 / substeps)
        t3 = clock()
        unit.time_s = unit.stepper.time_s
        unit._outputs = unit._compute_outputs()
        y = unit.get_outputs()
        t4 = clock()
        self.parts.append((t1 - t0, t2 - t1, t3 - t2, t4 - t3))
        self.outputs.append(y)

    def result(self) -> dict:
        """Medians per step (robust to bursts of load from other work), counts, accuracy."""
        parts = np.array(self.parts) * 1e6
        solver = self.unit.stepper.solver
        n = len(self.parts)
        timers = {name: getattr(solver.timer, name) / n * 1e6 for name in TIMERS}
        result = {
            "us": np.median(parts, axis=0),
            "total": float(np.median(parts.sum(axis=1))),
            "poses": np.array([y["pose"] for y in self.outputs]),
            "drift": max(rod_error(y) for y in self.outputs),
            "newton": solver.it.newtonStepsCount / n,
            "jacobians": solver.it.newtonJacobiCount / n,
            "timers": timers,
        }
        self.unit.end()
        return result


def rod_error(y: dict) -> float:
    diff = platform_points(GEOM, y["pose"]) - crank_tips(GEOM, y["theta"])
    return float(np.max(np.abs(np.linalg.norm(diff, axis=1) - GEOM.rod_length)))


def run_all(variants: tuple[Variant, ...], theta_d: np.ndarray) -> dict[str, dict]:
    """Every variant advanced one step in turn, so all see the same machine load."""
    runners = [Runner(v) for v in variants]
    for k, th in enumerate(theta_d):
        for r in runners:
            r.step(k, th)
    return {r.variant.label: r.result() for r in runners}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1000)
    args = parser.parse_args()
    theta_d, ik_us = commands(args.steps)
    ref = run_all((REFERENCE,), theta_d)[REFERENCE.label]
    best = run_all(VARIANTS, theta_d)
    old = best[OLD_DEFAULT]["total"]
    print(f"{args.steps} steps of 1 ms, position mode, median cost per step, variants interleaved")
    print(f"IK alone {ik_us:.1f} us per call (outside the plant's step path)")
    print(
        f"{'variant':34s} {'total':>6s} {'inputs':>6s} {'PID+set':>7s} {'solver':>6s} "
        f"{'outputs':>7s} {'share':>5s} {'x old':>5s} {'RTF':>5s} {'Newton':>6s} {'Jac':>4s} "
        f"{'pose err':>8s} {'rod err':>8s}"
    )
    for v in VARIANTS:
        r = best[v.label]
        err = float(np.max(np.abs(r["poses"] - ref["poses"])))
        ins, pid, solver, outs = r["us"]
        print(
            f"{v.label:34s} {r['total']:6.1f} {ins:6.1f} {pid:7.1f} {solver:6.1f} {outs:7.1f} "
            f"{solver / r['total']:5.0%} {old / r['total']:5.2f} {1e3 / r['total']:5.2f} "
            f"{r['newton']:6.2f} {r['jacobians']:4.1f} {err:8.1e} {r['drift']:8.1e}"
        )
    print(
        "us per 1 ms step; share = solver / total; x old = speed-up over the old default; "
        "RTF = real-time factor of the plant alone; Newton, Jac = iterations and Jacobians per "
        "step; pose err = max |pose - reference| (m, rad); rod err = max |rod length - L| (m)"
    )
    default, fresh = best[VARIANTS[0].label], best[FRESH]
    for label, r in (("default", default), ("fresh Jacobian", fresh)):
        timers = ", ".join(f"{k} {t:.1f}" for k, t in r["timers"].items())
        print(f"{label} solver, Exudyn timers in us per step: {timers}")
    gain = fresh["total"] / default["total"]
    solver_gain = fresh["us"][2] / default["us"][2]
    agree = float(np.max(np.abs(default["poses"] - fresh["poses"])))
    print(
        f"Jacobian kept across steps (default) vs fresh every step: {default['total']:.1f} vs "
        f"{fresh['total']:.1f} us per step (x{gain:.2f}; solver alone x{solver_gain:.2f}), "
        f"{default['jacobians']:.2f} vs {fresh['jacobians']:.2f} Jacobians and "
        f"{default['newton']:.2f} vs {fresh['newton']:.2f} Newton iterations per step, "
        f"poses agree to {agree:.1e}"
    )
    rtf = max(1e3 / r["total"] for r in best.values())
    fastest = max(best, key=lambda k: 1e3 / best[k]["total"])
    print(f"best real-time factor of the plant alone: {rtf:.2f} ({fastest})")
    if rtf < 10.0:
        print(f"10x real time needs <= 100 us per step: {1e3 / rtf - 100.0:.0f} us short")


if __name__ == "__main__":
    main()
