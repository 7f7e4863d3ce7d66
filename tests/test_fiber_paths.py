"""0-degree fiber paths on the Y mandrel: geometry checked against the mandrel model itself."""

from __future__ import annotations

import numpy as np
import pytest

from afp_cell.mandrel import YMandrel
from planning.errors import PlanningError
from planning.fiber_paths import STAND_OFF, fiber_path, layup

MANDREL = YMandrel()


@pytest.mark.parametrize("branches", [(1, 2), (1, 3), (2,)])
def test_reference_path_is_continuous_and_parallel_to_each_axis(branches):
    p = fiber_path(MANDREL, branches)
    assert p.bridge == 0.0 and np.all(p.branch > 0)
    for b in branches:
        rows = p.branch == b
        axis = MANDREL.branch(b).frame()[:, 2]
        np.testing.assert_allclose(p.tangent[rows], np.broadcast_to(axis, (rows.sum(), 3)))
    steps = np.linalg.norm(np.diff(p.point, axis=0), axis=1)
    assert steps.max() <= 0.002 + 1e-12  # continuous: no jump anywhere
    length = sum(MANDREL.branch(b).length for b in branches)
    assert p.s[-1] == pytest.approx(length)


def test_samples_lie_on_the_surface_with_the_roller_at_the_stand_off_along_the_normal():
    for p in layup(MANDREL, (1, 2), curves=3, delta=0.004):
        on = p.branch > 0
        for point, roller, normal, b in zip(
            p.point[on], p.roller_origin[on], p.normal[on], p.branch[on], strict=True
        ):
            branch = MANDREL.branch(int(b))
            surface, n_closest, dist = branch.closest(point)
            assert abs(dist) < 1e-12
            _, n_roller, stand_off = branch.closest(roller)
            assert stand_off == pytest.approx(STAND_OFF, abs=1e-12)
            np.testing.assert_allclose(n_roller, normal, atol=1e-12)
        np.testing.assert_allclose(np.einsum("ij,ij->i", p.normal, p.tangent), 0.0, atol=1e-12)
        frames = p.roller_frames()
        rot = frames[:, :3, :3]
        np.testing.assert_allclose(
            rot.transpose(0, 2, 1) @ rot, np.broadcast_to(np.eye(3), rot.shape), atol=1e-12
        )
        np.testing.assert_allclose(np.linalg.det(rot), 1.0, atol=1e-12)
        np.testing.assert_allclose(frames[:, :3, 2], -p.normal)  # tool axis into the surface


def test_arc_length_spacing_is_uniform():
    p = fiber_path(MANDREL, (1, 2), spacing=0.003)
    ds = np.diff(p.s)
    assert np.ptp(ds) < 1e-12 and ds[0] <= 0.003
    chord = np.linalg.norm(np.diff(p.point, axis=0), axis=1)
    straight = np.diff(p.branch) == 0  # chords equal arc length on a generator line
    np.testing.assert_allclose(chord[straight], ds[straight], rtol=1e-10)


def test_offset_curves_keep_a_constant_geodesic_distance_and_a_stage_angle():
    delta = 0.005
    ref, off = fiber_path(MANDREL, (1, 2)), fiber_path(MANDREL, (1, 2), offset=delta)
    r = MANDREL.radius
    assert off.stage_angle == pytest.approx(-delta / r)
    for b in (1, 2):
        n_ref, n_off = ref.normal[ref.branch == b][0], off.normal[off.branch == b][0]
        geodesic = r * np.arccos(np.clip(n_ref @ n_off, -1, 1))
        assert geodesic == pytest.approx(delta, rel=1e-9)
        axis = MANDREL.branch(b).frame()[:, 2]
        assert (n_off - n_ref) @ axis == pytest.approx(0.0, abs=1e-12)  # orthogonal offset
    # the stage turn brings the trunk's offset line back onto the reference line
    c, s = np.cos(off.stage_angle), np.sin(off.stage_angle)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    trunk = off.branch == 1
    back = off.point[trunk] @ rz.T
    line = ref.point[ref.branch == 1]
    np.testing.assert_allclose(
        back[:, :2], np.broadcast_to(line[0, :2], back[:, :2].shape), atol=1e-12
    )
    assert line[0, 2] == back[0, 2] and back[-1, 2] <= MANDREL.trunk_length
    assert 0.0 < off.bridge < 2 * delta  # the offset lines of two branches miss at the junction


def test_bad_path_requests_are_refused():
    with pytest.raises(PlanningError, match="branch 1 then"):
        fiber_path(MANDREL, (2, 3))
    with pytest.raises(PlanningError, match="spacing must be > 0"):
        fiber_path(MANDREL, (1, 2), spacing=0.0)
    with pytest.raises(PlanningError, match="half the circumference"):
        fiber_path(MANDREL, (1,), offset=1.0)


def test_cosim_plan_paths_writes_csv_and_png(tmp_path, capsys):
    from cosim.cli import main

    assert main(["plan", "paths", "--curves", "2", "--delta", "0.004", "-o", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "curve 1: offset 4.0 mm" in out and "bridge" in out
    rows = np.genfromtxt(tmp_path / "paths.csv", delimiter=",", names=True)
    ref = fiber_path(MANDREL, (1, 2), spacing=0.002)
    first = rows[rows["curve"] == 0]
    np.testing.assert_allclose(first["roller_y"], ref.roller_origin[:, 1])
    assert set(np.unique(rows["curve"])) == {0.0, 1.0}
    assert (tmp_path / "paths.png").stat().st_size > 10_000
