"""LockstepSolver's Newton-matrix reuse on the 6-RSS plant: accuracy, closure, determinism,
rollback; and the paths without reuse (RK44, fresh-matrix Newmark) drive Exudyn as before."""

from __future__ import annotations

import exudyn as exu
import numpy as np
import pytest

from afp_cell.m20ia import M20iAParameters
from afp_cell.rss_geometry import RSSGeometry
from afp_cell.rss_kinematics import crank_tips, inverse_kinematics, platform_points
from plant_exudyn.lockstep import LockstepConfig, LockstepError, LockstepSolver
from plant_exudyn.parallel_robot import ParallelRobotUnit
from plant_exudyn.serial_robot import build_serial_robot

GEOM = RSSGeometry()
MS = 1_000_000
NAMES = ("theta", "theta_dot", "pose", "pose_dot", "stage", "mandrel_pose")


def sway(t: float) -> dict:
    """A smooth 6-axis motion (desired crank angles by the IK), the stage turning slowly."""
    ramp = min(1.0, t / 0.2)
    wave = np.array([0.02, 0.015, 0.01, 0.05, -0.04, 0.06]) * np.sin(
        np.array([3, 2, 4, 2, 3, 1]) * t
    )
    pose = GEOM.home_pose() + ramp * wave
    return {"theta_d": inverse_kinematics(GEOM, pose), "stage_d": np.array([0.5 * t])}


def spin(t: float) -> dict:
    """sway with the stage at 40 rad/s: Newton needs ~6 iterations per step even when fresh."""
    return {**sway(t), "stage_d": np.array([40.0 * t])}


def started(reuse: bool, tolerance: float = 1e-8) -> ParallelRobotUnit:
    unit = ParallelRobotUnit("parallel", reuse_jacobian=reuse, newton_tolerance=tolerance)
    unit.setup({}, 0)
    unit.start()
    return unit


def run(unit: ParallelRobotUnit, steps: int, command=sway, start: int = 0) -> np.ndarray:
    """Outputs after each 1 ms step, one row per step."""
    rows = []
    for k in range(start, start + steps):
        unit.set_inputs(command(k * 1e-3))
        unit.do_step(k * MS, MS)
        y = unit.get_outputs()
        rows.append(np.concatenate([y[n] for n in NAMES]))
    return np.array(rows)


def counts(unit: ParallelRobotUnit) -> tuple[int, int]:
    """(Newton iterations, Newton matrices) since the solver was initialised."""
    it = unit.stepper.solver.it
    return it.newtonStepsCount, it.newtonJacobiCount


def trajectory(reuse: bool, tolerance: float, steps: int = 500) -> np.ndarray:
    unit = started(reuse, tolerance)
    rows = run(unit, steps)
    unit.end()
    return rows[:, :12]  # crank angles and rates: the coordinates the plant integrates


def test_reuse_keeps_the_newton_matrix_across_steps():
    """The point of the option: a fresh matrix on a minority of steps instead of every step,
    for about one more Newton iteration on the steps that keep it."""
    fresh, kept = started(False), started(True)
    run(fresh, 300)
    run(kept, 300)
    iterations_fresh, matrices_fresh = counts(fresh)
    iterations_kept, matrices_kept = counts(kept)
    assert matrices_fresh >= 300  # at least one per call without reuse
    assert matrices_kept < 300 / 3
    assert iterations_kept < iterations_fresh + 1.5 * 300


def test_reuse_agrees_with_the_fresh_matrix_to_the_newton_tolerance():
    """Both runs solve the same Newmark equations to the same residual test; only the path to
    it differs. At the plant's relative tolerance 1e-8 the crank angles agree to 1e-8 x 0.1
    (the motion's scale in rad) = 1e-9 over 0.5 s, and the rates to that times the Newmark
    velocity factor gamma / (beta h) = 2000 per second. The difference to a tight reference
    (1e-11) shrinks with the tolerance: > 100x from 1e-7 to 1e-10."""
    kept, fresh = trajectory(True, 1e-8), trajectory(False, 1e-8)
    np.testing.assert_allclose(kept[:, :6], fresh[:, :6], rtol=0, atol=1e-9)
    np.testing.assert_allclose(kept[:, 6:], fresh[:, 6:], rtol=0, atol=2000 * 1e-9)
    reference = trajectory(False, 1e-11)
    loose = np.max(np.abs(trajectory(True, 1e-7) - reference)[:, :6])
    tight = np.max(np.abs(trajectory(True, 1e-10) - reference)[:, :6])
    assert tight < loose / 100.0, (loose, tight)


def rod_error(rows: np.ndarray) -> float:
    theta, pose = rows[:, 0:6], rows[:, 12:18]
    worst = 0.0
    for th, p in zip(theta, pose, strict=True):
        lengths = np.linalg.norm(platform_points(GEOM, p) - crank_tips(GEOM, th), axis=1)
        worst = max(worst, float(np.max(np.abs(lengths - GEOM.rod_length))))
    return worst


def test_rods_stay_on_length_with_the_kept_matrix():
    """The rods are position-level constraints solved to the Newton tolerance at every step,
    whatever matrix Newton iterates with: no drift, also with the stage spinning (where the
    option falls back to fresh matrices on most steps)."""
    for command in (sway, spin):
        unit = started(True)
        rows = run(unit, 500, command)
        unit.end()
        assert rod_error(rows[::10]) < 1e-9, command.__name__


def test_spinning_stage_needs_no_more_matrices_than_without_reuse():
    """When Newton struggles on every step, the matrix is refreshed on the next step: the
    option does not turn into extra matrices (and the motion agrees to the tolerance)."""
    fresh, kept = started(False), started(True)
    a, b = run(fresh, 300, spin), run(kept, 300, spin)
    assert counts(kept)[1] <= counts(fresh)[1]
    np.testing.assert_allclose(a[:, 0:6], b[:, 0:6], rtol=0, atol=1e-8)


def test_repeated_runs_are_bit_identical():
    first, second = started(True), started(True)
    assert np.array_equal(run(first, 300, spin), run(second, 300, spin))


def test_restore_continues_bit_exactly_and_with_a_fresh_matrix():
    """A restore rebuilds the matrix (it is not part of the snapshot); so does a save, so the
    continuation after the save and after each restore are the same computation."""
    unit = started(True)
    run(unit, 120)
    snapshot = unit.save_state()
    first = run(unit, 72, start=120)
    unit.restore_state(snapshot)
    matrices = counts(unit)[1]
    second = run(unit, 1, start=120)
    assert counts(unit)[1] == matrices + 1  # a fresh matrix right after the restore
    second = np.vstack([second, run(unit, 71, start=121)])
    assert counts(unit)[1] < matrices + 72 / 3  # and kept again afterwards
    unit.restore_state(snapshot)
    third = run(unit, 72, start=120)
    assert np.array_equal(first, second)
    assert np.array_equal(first, third)
    matrices = counts(unit)[1]
    run(unit, 1, start=192)
    assert counts(unit)[1] == matrices  # here the step keeps it: the restore made the difference


def bare_run(config: LockstepConfig, mbs: exu.MainSystem, steps: int) -> None:
    """The Exudyn protocol of the project's notes, by hand: one solver, InitializeSolver once,
    then per macro step both times, the step size and SolveSteps."""
    stepper = LockstepSolver(mbs, config)  # for its settings only
    settings = stepper.settings
    solver = exu.MainSolverExplicit() if config.explicit else exu.MainSolverImplicitSecondOrder()
    settings.timeIntegration.startTime = 0.0
    settings.timeIntegration.endTime = 1.0
    settings.timeIntegration.numberOfSteps = 1
    assert solver.InitializeSolver(mbs, settings)
    t = 0.0
    for _ in range(steps):
        end = t + 1e-3
        it = solver.it
        it.startTime = it.currentTime = t
        it.endTime = end + 4.0 * float(np.spacing(end)) + 1e-14
        it.maxStepSize, it.numberOfSteps = 1e-3, 1
        assert solver.SolveSteps(mbs, settings)
        t = end
    solver.FinalizeSolver(mbs, settings)


def serial_robot() -> tuple[exu.SystemContainer, exu.MainSystem, object]:
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    robot = build_serial_robot(
        mbs, M20iAParameters(), np.array([0.3, 0.4, -0.2, 0.8, -0.6, 0.5]), np.full(6, 0.5)
    )
    mbs.Assemble()
    mbs.SetObjectParameter(robot.tree, "jointForceVector", [30.0, -200.0, 150.0, 2.0, -5.0, 0.3])
    return sc, mbs, robot


@pytest.mark.parametrize("solver", ["RK44", "NewmarkIndex3"])
def test_without_reuse_the_stepper_drives_exudyn_as_the_bare_protocol(solver):
    """RK44 (the serial robot's solver) and Newmark with reuse off: bit-identical to the bare
    Exudyn protocol, save/restore calls in between included (they only arm the reuse flag)."""
    config = LockstepConfig(solver=solver)
    _, mbs, robot = serial_robot()
    stepper = LockstepSolver(mbs, config)
    stepper.initialize(0.0)
    for k in range(200):
        if k % 50 == 25:
            stepper.restore_state(stepper.save_state())
        stepper.advance((k + 1) * 1e-3, 1, 1e-3)
    stepped = np.concatenate([robot.q(), robot.qd()])
    _, mbs_bare, robot_bare = serial_robot()
    bare_run(config, mbs_bare, 200)
    assert np.array_equal(stepped, np.concatenate([robot_bare.q(), robot_bare.qd()]))


def test_reuse_is_refused_where_it_cannot_work():
    with pytest.raises(ValueError, match="implicit solver"):
        LockstepConfig(solver="RK44", reuse_jacobian=True)
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    node = mbs.AddNode(exu.itemInterface.NodePoint(referenceCoordinates=[0.0, 0.0, 0.0]))
    mbs.AddObject(exu.itemInterface.MassPoint(nodeNumber=node, mass=1.0))
    mbs.AddSensor(
        exu.itemInterface.SensorNode(
            nodeNumber=node, storeInternal=True, outputVariableType=exu.OutputVariableType.Position
        )
    )
    mbs.Assemble()
    with pytest.raises(LockstepError, match="records sensor 0"):
        LockstepSolver(mbs, LockstepConfig(solver="NewmarkIndex3", reuse_jacobian=True))
