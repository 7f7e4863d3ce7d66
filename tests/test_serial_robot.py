"""The M-20iA Exudyn plant unit: energy, lockstep exactness, rollback, failures, outputs."""

from __future__ import annotations

import exudyn as exu
import numpy as np
import pytest

from afp_cell.m20ia import M20iAParameters
from afp_cell.poses import transform_to_pose
from controllers.serial_dynamics import SerialDynamics
from plant_exudyn.lockstep import LockstepSolver
from plant_exudyn.serial_robot import SerialRobotUnit, build_serial_robot

MS = 1_000_000
Q0 = np.array([0.3, 0.4, -0.2, 0.8, -0.6, 0.5])
QD0 = np.array([0.5, -0.4, 0.6, 1.0, -1.2, 2.0])
TAU = np.array([30.0, -200.0, 150.0, 2.0, -5.0, 0.3])


def _unit(**kwargs) -> SerialRobotUnit:
    unit = SerialRobotUnit("robot", **kwargs)
    unit.setup({"q0": Q0, "qd0": QD0}, 0)
    return unit


def _run(unit, n, tau=TAU, t0=0):
    for k in range(n):
        unit.set_inputs({"tau": tau})
        unit.do_step(t0 + k * MS, MS)
    return np.concatenate([unit.get_outputs()["q"], unit.get_outputs()["qd"]])


def test_free_swing_conserves_kinetic_plus_potential_energy():
    """No friction, no torque: T + V is constant; RK44 at 1 ms keeps it to 1e-7 relative."""
    params = M20iAParameters().without_friction()
    unit = SerialRobotUnit("robot", params=params)
    unit.setup({"q0": Q0, "qd0": QD0, "viscous": np.zeros(6), "coulomb": np.zeros(6)}, 0)
    unit.start()
    robot = unit.model
    masses = np.array([m for m, _, _ in params.link_inertia_data()])
    g = np.array(params.gravity)

    def energy():
        m = robot.mbs.ComputeItem(robot.tree, exu.ComputeItemType.MassMatrix)
        qd = robot.qd()
        return 0.5 * qd @ np.array(m) @ qd - masses @ (robot.com_positions() @ g)

    e0 = energy()
    kinetic0 = 0.5 * QD0 @ np.array(SerialDynamics(params).M(Q0)) @ QD0
    values = []
    for k in range(1000):
        unit.do_step(k * MS, MS)
        values.append(energy())
    drift = np.max(np.abs(np.array(values) - e0))
    assert kinetic0 > 10.0  # the swing really moves
    assert drift < 1e-7 * (abs(e0) + kinetic0)


def test_lockstep_steps_equal_one_long_solve_bit_for_bit():
    unit = _unit()
    unit.start()
    stepped = _run(unit, 500)
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    robot = build_serial_robot(mbs, M20iAParameters(), Q0, QD0)
    mbs.Assemble()
    mbs.SetObjectParameter(robot.tree, "jointForceVector", TAU)
    solver = LockstepSolver(mbs)
    solver.initialize(0.0)
    solver.advance(0.5, 500, 1e-3)
    long = np.concatenate([robot.q(), robot.qd()])
    assert np.array_equal(stepped, long)


def test_save_restore_continuation_is_bit_exact():
    unit = _unit()
    unit.start()
    _run(unit, 200)
    snapshot = unit.save_state()
    first = _run(unit, 300, tau=-TAU, t0=200 * MS)
    unit.restore_state(snapshot)
    again = _run(unit, 300, tau=-TAU, t0=200 * MS)
    assert np.array_equal(first, again)
    assert not np.array_equal(first, _run(unit, 1, t0=500 * MS))  # it does move on


def test_substeps_converge_at_fourth_order():
    """RK44 on the smooth (frictionless) robot: error(h) ~ c h^4 across substeps 1, 2, 4.

    (With the tanh Coulomb term, eps = 0.01 rad/s, the observed order drops to ~3.5.)
    """
    runs = {}
    for n in (1, 2, 4):
        unit = SerialRobotUnit("robot", substeps=n)
        unit.setup({"q0": Q0, "qd0": QD0, "viscous": np.zeros(6), "coulomb": np.zeros(6)}, 0)
        unit.start()
        runs[n] = _run(unit, 200)
    coarse = np.max(np.abs(runs[1] - runs[4]))
    fine = np.max(np.abs(runs[2] - runs[4]))
    assert coarse < 1e-5
    assert 12.0 < coarse / fine < 22.0  # c h^4 (1 - 1/256) / (c h^4 (1/16 - 1/256)) = 17


def test_nan_torque_raises_a_clear_error():
    unit = _unit()
    unit.start()
    unit.set_inputs({"tau": np.array([0.0, np.nan, 0.0, 0.0, 0.0, 0.0])})
    with pytest.raises(RuntimeError, match="tau is not finite"):
        unit.do_step(0, 1_000_000)  # checked once per step, where the torque is applied


def test_outputs_poses_and_limit_flag():
    unit = SerialRobotUnit("robot")
    q0 = np.array([0.2, 0.3, -0.4, 0.5, 0.6, -0.7])
    unit.setup({"q0": q0}, 0)
    unit.start()
    out = unit.get_outputs()
    t = np.array(SerialDynamics(M20iAParameters()).flange_transform(q0))
    assert np.allclose(out["ee_pose"], transform_to_pose(t), atol=1e-12)
    # F_r: same orientation as F_es, 0.25 m further along the tool axis
    assert np.allclose(out["roller_pose"][3:], out["ee_pose"][3:], atol=1e-12)
    assert np.allclose(out["roller_pose"][:3], t[:3, 3] + 0.25 * t[:3, 2], atol=1e-12)
    assert out["limit_violation"][0] == 0.0
    beyond = SerialRobotUnit("robot")
    beyond.setup({"q0": np.array([0.0, 0.0, 0.0, 0.0, 2.6, 0.0])}, 0)  # J5 limit 2.443
    beyond.start()
    assert beyond.get_outputs()["limit_violation"][0] == 1.0


def test_gravity_holds_robot_static_under_gravity_torque():
    """tau = G(q) from the independent CasADi model keeps the frictionless robot at rest."""
    params = M20iAParameters().without_friction()
    unit = SerialRobotUnit("robot", params=params)
    unit.setup({"q0": Q0, "viscous": np.zeros(6), "coulomb": np.zeros(6)}, 0)
    unit.start()
    g = np.array(SerialDynamics(params).G(Q0)).ravel()
    for k in range(200):
        unit.set_inputs({"tau": g})
        unit.do_step(k * MS, MS)
    assert np.max(np.abs(unit.get_outputs()["q"] - Q0)) < 1e-10
