"""Kinematics of the 6-RSS robot and the Y mandrel geometry: closed forms and round trips."""

from __future__ import annotations

import numpy as np
import pytest

from afp_cell import rss_kinematics as kin
from afp_cell.mandrel import FitEnvelope, MandrelFitError, YMandrel, check_fit
from afp_cell.rss_geometry import CRANK_LIMIT, RSSGeometry

GEOM = RSSGeometry()
SPAN = np.array([0.02, 0.02, 0.03, 0.1, 0.1, 0.1])


def random_poses(n: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [GEOM.home_pose() + rng.uniform(-1.0, 1.0, 6) * SPAN for _ in range(n)]


def test_home_pose_puts_every_crank_at_zero():
    np.testing.assert_allclose(kin.inverse_kinematics(GEOM, GEOM.home_pose()), 0.0, atol=1e-14)


@pytest.mark.parametrize("pose", random_poses(20))
def test_ik_satisfies_every_rod_length(pose):
    theta = kin.inverse_kinematics(GEOM, pose)
    lengths = np.linalg.norm(kin.platform_points(GEOM, pose) - kin.crank_tips(GEOM, theta), axis=1)
    np.testing.assert_allclose(lengths, GEOM.rod_length, rtol=0, atol=1e-14)


@pytest.mark.parametrize("pose", random_poses(20, seed=1))
def test_fk_inverts_ik(pose):
    theta = kin.inverse_kinematics(GEOM, pose)
    np.testing.assert_allclose(kin.forward_kinematics(GEOM, theta), pose, rtol=0, atol=1e-10)


def test_inverse_jacobian_matches_finite_differences_of_ik():
    pose = random_poses(1, seed=2)[0]
    h = 1e-6
    numeric = np.column_stack(
        [
            (
                kin.inverse_kinematics(GEOM, pose + h * e)
                - kin.inverse_kinematics(GEOM, pose - h * e)
            )
            / (2 * h)
            for e in np.eye(6)
        ]
    )
    np.testing.assert_allclose(kin.inverse_jacobian(GEOM, pose), numeric, atol=1e-7)


def test_task_jacobian_maps_crank_rates_to_pose_rates():
    pose = random_poses(1, seed=3)[0]
    theta = kin.inverse_kinematics(GEOM, pose)
    dtheta = np.array([1e-6, -2e-6, 0.5e-6, 1e-6, 3e-6, -1e-6])
    moved = kin.forward_kinematics(GEOM, theta + dtheta, guess=pose)
    predicted = kin.task_jacobian(GEOM, pose) @ dtheta
    np.testing.assert_allclose(moved - pose, predicted, atol=1e-10)


def test_angular_velocity_map_matches_rotation_derivative():
    from afp_cell.poses import euler_zyx_to_matrix

    pose, rate, h = random_poses(1, seed=4)[0], np.array([0, 0, 0, 0.3, -0.2, 0.5]), 1e-6
    r0 = euler_zyx_to_matrix(*pose[3:])
    r_dot = euler_zyx_to_matrix(*(pose + h * rate)[3:]) - euler_zyx_to_matrix(
        *(pose - h * rate)[3:]
    )
    w_skew = r_dot / (2 * h) @ r0.T
    omega = np.array([w_skew[2, 1], w_skew[0, 2], w_skew[1, 0]])
    np.testing.assert_allclose(kin.angular_velocity_map(pose) @ rate[3:], omega, atol=1e-8)


def test_unreachable_pose_names_the_leg():
    far = GEOM.home_pose() + np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.0])
    with pytest.raises(kin.ReachError, match=r"leg \d: anchor out of reach"):
        kin.inverse_kinematics(GEOM, far)


def test_crank_out_of_range_names_the_leg_and_the_range():
    # find a reachable pose along x whose first crank violates the actuator range
    for dx in np.linspace(0.0, 0.2, 401):
        pose = GEOM.home_pose() + np.array([dx, 0, 0, 0, 0, 0])
        theta = kin.inverse_kinematics(GEOM, pose, check_range=False)
        if np.any(np.abs(theta) >= CRANK_LIMIT):
            break
    else:
        pytest.fail("no pose along x exceeds the crank range")
    leg = int(np.argmax(np.abs(theta) >= CRANK_LIMIT))
    with pytest.raises(kin.ReachError, match=rf"leg {leg + 1}: crank angle .* outside") as info:
        kin.inverse_kinematics(GEOM, pose)
    assert info.value.leg == leg
    assert not kin.in_workspace(GEOM, pose)


def test_mandrel_surface_points_lie_on_their_branch_with_unit_normals():
    mandrel = YMandrel()
    for number in (1, 2, 3):
        for s, phi in [(0.01, 0.0), (0.07, 1.0), (0.12, -2.5)]:
            point, normal = mandrel.surface_point(number, s, phi)
            branch = mandrel.branch(number)
            surface, n2, dist = branch.closest(point)
            assert abs(dist) < 1e-14 and abs(np.linalg.norm(normal) - 1) < 1e-14
            np.testing.assert_allclose(normal, n2, atol=1e-12)
            axis = branch.frame()[:, 2]
            assert abs(normal @ axis) < 1e-14  # normal perpendicular to the 0-degree fiber path


def test_stand_off_point_is_found_at_distance_d_along_the_normal():
    mandrel, d = YMandrel(), 0.015
    point, normal = mandrel.surface_point(2, 0.1, 0.7)
    number, surface, n2, dist = mandrel.closest_surface_point(point + d * normal)
    assert number == 2 and abs(dist - d) < 1e-12
    np.testing.assert_allclose(surface, point, atol=1e-12)


def test_mandrel_mass_matches_cylinder_volumes():
    m = YMandrel()
    volume = np.pi * m.radius**2 * (m.trunk_length + 2 * m.branch_length)
    inertia = m.inertia()
    assert abs(inertia.mass - m.density * volume) < 1e-12
    assert abs(inertia.com[0]) < 1e-15 and abs(inertia.com[1]) < 1e-15  # symmetric Y
    assert np.all(np.linalg.eigvalsh(inertia.inertia_array()) > 0)


def test_default_mandrel_fits():
    check_fit(YMandrel())


@pytest.mark.parametrize(
    ("mandrel", "envelope", "message"),
    [
        (YMandrel(branch_angle=np.radians(150.0)), None, "below the stage table"),
        (YMandrel(base_offset=-0.02), None, "collide with the stage or the platform"),
        (YMandrel(branch_length=0.6), None, "exceeds"),
        (YMandrel(), FitEnvelope(max_radius=0.1), "sweeps"),
        (YMandrel(density=8000.0), None, "stage load"),
    ],
)
def test_mandrel_that_does_not_fit_is_rejected(mandrel, envelope, message):
    with pytest.raises(MandrelFitError, match=message):
        check_fit(mandrel, envelope)
