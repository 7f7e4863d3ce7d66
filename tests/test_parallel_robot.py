"""The Exudyn 6-RSS plant and its unit: DOF, closure, holding, energy, stage, errors, state."""

from __future__ import annotations

import dataclasses

import exudyn as exu
import numpy as np
import pytest

from afp_cell.rss_geometry import RSSGeometry
from afp_cell.rss_kinematics import (
    ReachError,
    crank_tips,
    forward_kinematics,
    inverse_kinematics,
    platform_points,
)
from afp_cell.rss_statics import static_crank_torques
from controllers.parallel_dynamics import ParallelDynamics
from plant_exudyn.parallel_robot import (
    LAYOUTS,
    ParallelRobotUnit,
    build_model,
)

GEOM = RSSGeometry()
MS = 1_000_000


def run(unit: ParallelRobotUnit, steps: int, command=None, start: int = 0) -> list[dict]:
    """Step `steps` x 1 ms; command(t) -> inputs dict."""
    out = []
    for k in range(start, start + steps):
        if command is not None:
            unit.set_inputs(command(k * 1e-3))
        unit.do_step(k * MS, MS)
        out.append(unit.get_outputs())
    return out


def sway(t: float) -> dict:
    """A smooth 6-axis motion inside the workspace, as desired crank angles by the IK."""
    ramp = min(1.0, t / 0.2)
    pose = GEOM.home_pose() + ramp * np.array(
        [0.02 * np.sin(3 * t), 0.015 * np.sin(2 * t), 0.01 * np.sin(4 * t), 0.05, -0.04, 0.06]
    ) * np.array([1, 1, 1, np.sin(2 * t), np.sin(3 * t), np.sin(t)])
    return {"theta_d": inverse_kinematics(GEOM, pose), "stage_d": np.array([0.5 * t])}


def started(**options) -> ParallelRobotUnit:
    unit = ParallelRobotUnit("parallel", **options)
    unit.setup({}, 0)
    unit.start()
    return unit


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
def test_system_has_seven_degrees_of_freedom(layout):
    dof = build_model(layout=layout).mbs.ComputeSystemDegreeOfFreedom()
    assert dof["degreeOfFreedom"] == 7 and dof["redundantConstraints"] == 0


@pytest.mark.parametrize("layout", ["rigid", "split"])
def test_exudyn_markers_sit_where_the_kinematics_puts_them(layout):
    pose = GEOM.home_pose() + np.array([0.01, -0.02, 0.01, 0.1, -0.05, 0.08])
    model = build_model(pose0=pose, layout=layout)
    mbs = model.mbs
    pos = np.array(
        [
            [mbs.GetMarkerOutput(m, exu.OutputVariableType.Position) for m in pair]
            for pair in model.rod_markers
        ]
    )
    np.testing.assert_allclose(
        pos[:, 0], crank_tips(GEOM, inverse_kinematics(GEOM, pose)), atol=1e-14
    )
    np.testing.assert_allclose(pos[:, 1], platform_points(GEOM, pose), atol=1e-14)


def test_rods_keep_their_length_and_pose_matches_forward_kinematics():
    """2 s of 6-axis motion. The rods are index-3 (position-level) constraints solved to the
    Newton tolerance at every step, so the drift cannot accumulate: 2 s shows the bound."""
    unit = started()
    worst = 0.0
    for y in run(unit, 2000, sway)[::50]:
        lengths = np.linalg.norm(
            platform_points(GEOM, y["pose"]) - crank_tips(GEOM, y["theta"]), axis=1
        )
        worst = max(worst, float(np.max(np.abs(lengths - GEOM.rod_length))))
        np.testing.assert_allclose(
            forward_kinematics(GEOM, y["theta"], guess=y["pose"]), y["pose"], atol=1e-9
        )
    assert worst < 1e-9
    unit.end()


def test_position_mode_tracks_and_holds():
    unit = started()
    ys = run(unit, 1000, sway)
    desired = sway(1.0)["theta_d"]
    assert np.max(np.abs(ys[-1]["theta"] - desired)) < 2e-3  # PID lag on a moving target
    unit.end()


def test_preloaded_pid_holds_pose0_at_rest():
    """The PID starts with the CasADi model's static torques: the Exudyn plant must not move."""
    pose0 = GEOM.home_pose() + np.array([0.01, 0.0, 0.02, 0.0, 0.05, 0.0])
    unit = ParallelRobotUnit("parallel")
    unit.setup({"pose0": pose0}, 0)
    unit.set_inputs({"theta_d": inverse_kinematics(GEOM, pose0)})
    unit.start()
    y = run(unit, 300)[-1]
    np.testing.assert_allclose(y["pose"], pose0, atol=1e-7)
    assert np.max(np.abs(y["pose_dot"])) < 1e-6


def test_undamped_torque_mode_conserves_energy():
    """PIDs off, no friction, constant crank torques: T + V - tau.theta is a constant of motion.
    Energy from the CasADi model's M and V, motion from the Exudyn plant."""
    geom = dataclasses.replace(GEOM, crank_damping=0.0, stage_damping=0.0)
    dyn = ParallelDynamics(geom)
    unit = ParallelRobotUnit("parallel", input_mode="torque", geometry=geom)
    unit.setup({"stage_gains": np.zeros(3)}, 0)
    hold = static_crank_torques(geom, unit.mandrel, geom.home_pose())
    tau = hold + np.array([0.5, -0.5, 0.3, 0.0, 0.4, -0.3])
    unit.set_inputs({"tau": tau})
    unit.start()

    def energy() -> tuple[float, float]:
        q, qd = unit.model.coordinates()
        x, xd = q[6:], qd[6:]
        kinetic = 0.5 * xd @ np.asarray(dyn.mass_matrix(x)) @ xd
        return float(kinetic + float(dyn.potential(x)) - tau @ q[:6]), float(kinetic)

    start = unit.get_outputs()["pose"]
    values = [energy()]
    for k in range(200):
        unit.do_step(k * MS, MS)
        values.append(energy())
    total = np.array([v[0] for v in values])
    kinetic = max(v[1] for v in values)
    assert np.max(np.abs(unit.get_outputs()["pose"] - start)) > 1e-3  # it really moved
    assert kinetic > 1e-3
    assert np.max(np.abs(total - total[0])) < 1e-4 * kinetic


def test_stage_angle_is_unwrapped_over_several_turns():
    unit = started()
    ys = run(unit, 300, lambda t: {"stage_d": np.array([40.0 * t])})
    assert ys[-1]["stage"][0] > 2 * np.pi
    assert np.all(np.diff([y["stage"][0] for y in ys]) > -1e-9)
    assert abs(ys[-1]["stage"][0] - 40.0 * 0.3) < 0.5  # the stage servo follows the ramp


def test_mandrel_pose_follows_platform_and_stage():
    unit = started()
    ys = run(unit, 100, lambda t: {"stage_d": np.array([2.0 * t])})
    y = ys[-1]
    assert abs(y["mandrel_pose"][2] - (y["pose"][2] + GEOM.stage_height)) < 1e-3
    expected_yaw = (y["pose"][3] + y["stage"][0] + np.pi) % (2 * np.pi) - np.pi
    assert abs(y["mandrel_pose"][3] - expected_yaw) < 1e-3


def test_desired_crank_out_of_range_names_the_leg():
    unit = started()
    theta_d = np.zeros(6)
    theta_d[2] = 1.1
    with pytest.raises(ReachError, match=r"leg 3: crank angle 1\.1000 rad outside"):
        unit.set_inputs({"theta_d": theta_d})


def test_unreachable_initial_pose_is_rejected():
    unit = ParallelRobotUnit("parallel")
    with pytest.raises(ReachError, match="leg"):
        unit.setup({"pose0": np.array([0.0, 0.0, 0.4, 0.0, 0.0, 0.0])}, 0)


def spin(t: float) -> dict:
    """sway with the stage turning fast: several half turns in 0.2 s (the unwrap is exercised)."""
    return {**sway(t), "stage_d": np.array([40.0 * t])}


@pytest.mark.parametrize("layout", ["rigid", "split"])
def test_save_and_restore_give_bit_identical_continuation(layout):
    unit = started(layout=layout)
    run(unit, 150, spin)
    assert unit.get_outputs()["stage"][0] > np.pi  # past the first wrap
    snapshot = unit.save_state()
    first = run(unit, 60, spin, start=150)
    unit.restore_state(snapshot)
    second = run(unit, 60, spin, start=150)
    assert first[-1]["stage"][0] > 2 * np.pi
    for a, b in zip(first, second, strict=True):
        for name in a:
            assert np.array_equal(a[name], b[name]), name


def trajectory(layout: str, substeps: int, steps: int = 200) -> np.ndarray:
    unit = started(layout=layout, substeps=substeps)
    ys = run(unit, steps, spin)
    unit.end()
    names = ("theta", "theta_dot", "pose", "pose_dot", "stage", "mandrel_pose")
    return np.array([np.concatenate([y[n] for n in names]) for y in ys])


def test_rigid_and_tree_layouts_converge_to_the_same_motion():
    """Two formulations of one robot (Euler-parameter bodies vs minimal-coordinate trees) differ
    only by the integrator's O(h^2) error, which depends on the coordinates: halving the step
    must cut their difference ~4x. Every output is compared, pose_dot and the unwrapped stage
    included, so their recovery from the rigid bodies is exact (a wrong map would not shrink)."""
    diff = [np.max(np.abs(trajectory("rigid", n) - trajectory("split", n)), axis=0) for n in (1, 2)]
    moving = diff[0] > 1e-9  # components not at rest (round-off elsewhere)
    assert np.count_nonzero(moving) > 20
    ratio = diff[0][moving] / diff[1][moving]
    assert np.all(ratio > 3.0), ratio


def test_started_from_the_command_of_its_first_step_the_plant_matches_a_fine_reference():
    """The master hands the plant its connected inputs' start-time values before start(): the
    integrator's initial acceleration then comes from the force of the first step. After one
    1 ms step the cranks agree with a 200-substep reference to 1e-10 rad; started from a hold
    of the initial angles instead (the former workaround), the first step is off by ~1e-8."""
    pose0 = GEOM.home_pose()
    offset = 1e-6 * np.array([3.3, 3.7, -3.8, -3.0, 6.1, -6.4])  # a PBVS start command

    def first_step(substeps: int, hold: bool) -> np.ndarray:
        unit = ParallelRobotUnit("parallel", substeps=substeps)
        unit.setup({"pose0": pose0}, 0)
        theta0 = unit.get_outputs()["theta"]
        command = theta0 + offset
        unit.set_inputs({"theta_d": theta0 if hold else command})
        unit.start()
        unit.set_inputs({"theta_d": command})
        unit.do_step(0, MS)
        theta = unit.get_outputs()["theta"]
        unit.end()
        return theta

    reference = first_step(200, hold=False)
    assert np.max(np.abs(first_step(1, hold=False) - reference)) < 1e-10
    assert np.max(np.abs(first_step(1, hold=True) - reference)) > 1e-9
