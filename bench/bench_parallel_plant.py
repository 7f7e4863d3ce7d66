"""Cost of one 1 ms step of the 6-RSS plant unit, where it goes, and the alternatives.

Run: python bench/bench_parallel_plant.py [--steps N]

For every variant (tree layout, solver, Newton tolerance, substeps) the unit runs the same
prefix of one smooth 6-axis motion in position mode (desired crank angles precomputed
by the IK, so the IK is timed apart) and reports microseconds per step split into
set_inputs, PID + joint-force write, Exudyn solver (LockstepSolver.advance) and get_outputs,
the real-time factor of the plant alone, and its accuracy against a reference run (Newmark,
Newton tolerance 1e-13, 4 substeps): the largest pose deviation and the largest rod-length drift.
"""

from __future__ import annotations

import argparse
import time
import warnings
from dataclasses import dataclass

import numpy as np

from plant_exudyn.parallel_robot import ParallelRobotUnit
from plant_exudyn.rss_geometry import RSSGeometry
from plant_exudyn.rss_kinematics import crank_tips, inverse_kinematics, platform_points

GEOM = RSSGeometry()
MS = 1_000_000


@dataclass(frozen=True)
class Variant:
    label: str
    layout: str = "split"
    solver: str = "Newmark"
    tolerance: float = 1e-10
    substeps: int = 1


VARIANTS = (
    Variant("default: seven trees, Newmark idx3, tol 1e-10"),
    Variant("one multi-root tree", layout="single"),
    Variant("two trees (cranks, platform+stage)", layout="two"),
    Variant("generalized-alpha rho=1", solver="GeneralizedAlpha"),
    Variant("trapezoidal index-2", solver="TrapezoidalIndex2"),
    Variant("Newton tol 1e-8", tolerance=1e-8),
    Variant("Newton tol 1e-6", tolerance=1e-6),
    Variant("2 substeps", substeps=2),
)
REFERENCE = Variant("reference", tolerance=1e-13, substeps=4)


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


def run_variant(v: Variant, theta_d: np.ndarray) -> dict:
    unit = ParallelRobotUnit(
        "parallel",
        layout=v.layout,
        solver=v.solver,
        newton_tolerance=v.tolerance,
        substeps=v.substeps,
    )
    unit.setup({}, 0)
    unit.start()
    parts = np.zeros(4)
    poses, drift = [], 0.0
    clock = time.perf_counter
    for k, th in enumerate(theta_d):
        t0 = clock()
        unit.set_inputs({"theta_d": th, "stage_d": np.array([0.5 * k * 1e-3])})
        t1 = clock()
        unit._apply_forces(1e-3)  # the PID + force write that do_step performs first
        t2 = clock()
        unit.stepper.advance((k + 1) * 1e-3, unit.substeps, 1e-3 / unit.substeps)
        t3 = clock()
        y = unit.get_outputs()
        t4 = clock()
        parts += (t1 - t0, t2 - t1, t3 - t2, t4 - t3)
        poses.append(y["pose"])
        lengths = np.linalg.norm(
            platform_points(GEOM, y["pose"]) - crank_tips(GEOM, y["theta"]), axis=1
        )
        drift = max(drift, float(np.max(np.abs(lengths - GEOM.rod_length))))
    unit.end()
    us = parts / len(theta_d) * 1e6
    return {"us": us, "total": float(us.sum()), "poses": np.array(poses), "drift": drift}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1000)
    args = parser.parse_args()
    warnings.simplefilter("ignore", DeprecationWarning)
    theta_d, ik_us = commands(args.steps)
    ref = run_variant(REFERENCE, theta_d)
    print(f"{args.steps} steps of 1 ms, position mode; IK alone {ik_us:.1f} us per call")
    print(
        f"{'variant':44s} {'total':>7s} {'inputs':>7s} {'PID+set':>7s} {'solver':>7s} "
        f"{'outputs':>7s} {'RTF':>6s} {'pose err':>9s} {'rod drift':>9s}"
    )
    for v in VARIANTS:
        r = run_variant(v, theta_d)
        err = float(np.max(np.abs(r["poses"] - ref["poses"])))
        ins, pid, solver, outs = r["us"]
        print(
            f"{v.label:44s} {r['total']:7.1f} {ins:7.1f} {pid:7.1f} {solver:7.1f} {outs:7.1f} "
            f"{1e3 / r['total']:6.2f} {err:9.2e} {r['drift']:9.2e}"
        )
    print(
        "times in us per 1 ms step; RTF = real-time factor of the plant alone; pose err = max "
        "|pose - reference| (reference: Newmark, tol 1e-13, 4 substeps)"
    )


if __name__ == "__main__":
    main()
