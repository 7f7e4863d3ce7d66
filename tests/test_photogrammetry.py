"""Photogrammetry sensor model (C-Track 780): exactness, noise scaling, visibility, errors, and
the batched frame against the per-target, per-step reference it replaced."""

from __future__ import annotations

import numpy as np
import pytest

from afp_cell.poses import pose_to_transform, transform_to_pose, wrap_angle
from plant_exudyn.ctrack import CTrackSensor, SensorPlacement
from plant_exudyn.photogrammetry import CameraConfig
from plant_exudyn.reflectors import (
    COLLINEAR_TOL,
    ReflectorTarget,
    default_target,
    fit_rigid,
    fit_rigid_batch,
    line_spread,
)
from plant_exudyn.sensor_unit import PhotogrammetryUnit

DT_NS = 34_483_000


def make_unit(targets, pixel_noise=None, seed=0, **kw):
    unit = PhotogrammetryUnit("ctrack", targets=targets, **kw)
    params = {"seed": np.array([seed])}
    if pixel_noise is not None:
        params["pixel_noise"] = np.array([pixel_noise])
    unit.setup(params, 0)
    return unit


def measure(unit, t_ns=0, **inputs):
    unit.set_inputs({k: np.asarray(v, float) for k, v in inputs.items()})
    unit.do_step(t_ns, DT_NS)
    return unit.get_outputs()


def random_pose(rng, centre, spread=0.25, angle=0.5):
    return np.concatenate([centre + rng.uniform(-spread, spread, 3), rng.uniform(-angle, angle, 3)])


def sensor_pose(unit, world_pose):
    """The true pose of a body in F_s (what a perfect sensor reports)."""
    return transform_to_pose(unit.sensor.sensor_from_world @ pose_to_transform(world_pose))


def pose_diff(a, b):
    d = np.asarray(a) - np.asarray(b)
    return np.concatenate([d[:3], wrap_angle(d[3:])])


def rotation_angle(t_err):
    """Angle (rad) of the rotation part of a 4x4 error transform (robust near zero)."""
    r = t_err[:3, :3]
    return float(np.arctan2(np.linalg.norm(r - r.T) / (2 * np.sqrt(2)), (np.trace(r) - 1) / 2))


def test_noise_free_pose_is_exact_serial_and_world_frame():
    rng = np.random.default_rng(1)
    unit = make_unit(["serial_ee"], pixel_noise=0.0)
    world = make_unit(["serial_ee"], pixel_noise=0.0, report_frame="world")
    for k in range(8):
        true = random_pose(rng, np.array([1.0, 0.0, 0.8]))
        out = measure(unit, k * DT_NS, serial_ee_true=true)
        assert out["serial_ee_valid"][0] == 1.0
        np.testing.assert_allclose(
            pose_diff(out["serial_ee_pose"], sensor_pose(unit, true)), 0, atol=1e-9
        )
        out = measure(world, k * DT_NS, serial_ee_true=true)
        np.testing.assert_allclose(pose_diff(out["serial_ee_pose"], true), 0, atol=1e-9)


def test_noise_free_platform_and_relative_to_base():
    rng = np.random.default_rng(2)
    unit = make_unit(["platform", "base"], pixel_noise=0.0)
    for k in range(8):
        base = random_pose(rng, np.array([1.0, 0.0, 0.5]), spread=0.1, angle=0.05)
        # platform above the base with a small motion of its own, expressed in the base frame
        rel = np.concatenate([rng.uniform(-0.05, 0.05, 2), [0.3], rng.uniform(-0.2, 0.2, 3)])
        plat = transform_to_pose(pose_to_transform(base) @ pose_to_transform(rel))
        out = measure(unit, k * DT_NS, platform_true=plat, base_true=base)
        assert out["platform_valid"][0] == out["base_valid"][0] == out["platform_rel_valid"][0] == 1
        assert out["platform_used"][0] == 12 and out["base_used"][0] == 7
        np.testing.assert_allclose(
            pose_diff(out["platform_pose"], sensor_pose(unit, plat)), 0, atol=1e-9
        )
        np.testing.assert_allclose(
            pose_diff(out["base_pose"], sensor_pose(unit, base)), 0, atol=1e-9
        )
        np.testing.assert_allclose(pose_diff(out["platform_rel"], rel), 0, atol=1e-9)


def pose_errors(sensor, world_pose, sigma, n, seed):
    """(n, 2): position error norm (m) and rotation error angle (rad) of n noisy frames."""
    rng = np.random.default_rng(seed)
    t_true = sensor.sensor_from_world @ pose_to_transform(world_pose)
    out = []
    for _ in range(n):
        frame = sensor.measure({"serial_ee": world_pose}, rng, pixel_noise=sigma)["serial_ee"]
        err = np.linalg.solve(t_true, frame.transform)
        out.append((np.linalg.norm(frame.transform[:3, 3] - t_true[:3, 3]), rotation_angle(err)))
    return np.array(out)


@pytest.fixture(scope="module")
def sensor():
    return CTrackSensor([default_target("serial_ee")])


POSE = np.array([1.0, 0.0, 0.8, 0.3, -0.1, 0.2])


def test_error_grows_linearly_with_pixel_noise(sensor):
    """First-order error propagation: pose error proportional to pixel noise (ratio 4)."""
    lo = np.sqrt(np.mean(pose_errors(sensor, POSE, 0.05, 300, 7) ** 2, axis=0))
    hi = np.sqrt(np.mean(pose_errors(sensor, POSE, 0.20, 300, 8) ** 2, axis=0))
    ratio = hi / lo
    # 300 samples: RMS estimated to ~4 %; +-20 % band on the noise ratio 4
    assert np.all((ratio > 3.2) & (ratio < 4.8)), ratio


def test_default_noise_error_band(sensor):
    """Position error against the closed-form stereo estimate; both sub-millimetre.

    Per point, depth sigma = Z^2 / (f b) * sqrt(2) sigma_px (disparity noise), lateral sigma =
    Z / f * sigma_px / sqrt(2) per axis (two views); the fitted origin averages n points.
    """
    cfg = sensor.camera.config
    errs = pose_errors(sensor, POSE, cfg.pixel_noise, 300, 9)
    pos_rms, ang_rms = np.sqrt(np.mean(errs**2, axis=0))
    z = np.linalg.norm(sensor.to_sensor(POSE[None, :3])[0])
    s = cfg.pixel_noise
    depth = z**2 / (cfg.focal_px * cfg.baseline) * np.sqrt(2) * s
    lateral = z / cfg.focal_px * s / np.sqrt(2)
    predicted = np.sqrt(depth**2 + 2 * lateral**2) / np.sqrt(sensor.targets["serial_ee"].size)
    print(
        f"position RMS {pos_rms * 1e3:.3f} mm (closed form {predicted * 1e3:.3f} mm), "
        f"orientation RMS {np.degrees(ang_rms):.4f} deg"
    )
    assert 0.5 * predicted < pos_rms < 2.0 * predicted
    assert pos_rms < 1e-3  # sub-millimetre, as the thesis' measurements
    assert np.degrees(ang_rms) < 0.1


def test_hidden_and_out_of_view_reflectors_hold_the_pose():
    unit = make_unit(["serial_ee"], pixel_noise=0.05)
    good = POSE
    first = measure(unit, 0, serial_ee_true=good)
    assert first["serial_ee_valid"][0] == 1 and first["serial_ee_used"][0] == 8
    hidden = np.ones(8)
    hidden[:2] = 0.0  # only two reflectors left
    out = measure(unit, DT_NS, serial_ee_true=good + 0.01, serial_ee_hidden=hidden)
    assert out["serial_ee_valid"][0] == 0 and out["serial_ee_used"][0] == 2
    np.testing.assert_array_equal(out["serial_ee_pose"], first["serial_ee_pose"])
    far = np.array([1.0, 3.0, 0.8, 0, 0, 0])  # behind the measuring volume
    out = measure(unit, 2 * DT_NS, serial_ee_true=far, serial_ee_hidden=np.zeros(8))
    assert out["serial_ee_valid"][0] == 0 and out["serial_ee_used"][0] == 0
    np.testing.assert_array_equal(out["serial_ee_pose"], first["serial_ee_pose"])
    aside = np.array([5.0, 0.0, 0.8, 0, 0, 0])  # outside both images
    assert measure(unit, 3 * DT_NS, serial_ee_true=aside)["serial_ee_valid"][0] == 0
    back = measure(unit, 4 * DT_NS, serial_ee_true=good)
    assert back["serial_ee_valid"][0] == 1
    assert np.abs(pose_diff(back["serial_ee_pose"], first["serial_ee_pose"])).max() < 5e-3


def test_relative_pose_invalid_when_base_hidden():
    unit = make_unit(["platform", "base"])
    base, plat = np.array([1.0, 0, 0.5, 0, 0, 0]), np.array([1.0, 0, 0.8, 0, 0, 0])
    out = measure(unit, 0, platform_true=plat, base_true=base)
    assert out["platform_rel_valid"][0] == 1
    held = out["platform_rel"]
    out = measure(unit, DT_NS, platform_true=plat, base_true=base, base_hidden=np.ones(7))
    assert out["base_valid"][0] == 0 and out["platform_valid"][0] == 1
    assert out["platform_rel_valid"][0] == 0
    np.testing.assert_array_equal(out["platform_rel"], held)


def test_facing_test_with_normals():
    pts = default_target("serial_ee").points
    toward = tuple((0.0, 0.0, 1.0) for _ in pts)
    unit = make_unit(["serial_ee"], reflectors={"serial_ee": {"points": pts, "normals": toward}})
    # body z towards the cameras (world -y and up): reflectors face them; flipped: they do not
    facing = np.array([1.0, 0.0, 0.8, 0.0, 0.0, np.pi / 2 - 0.35])
    away = np.array([1.0, 0.0, 0.8, 0.0, 0.0, -np.pi / 2 - 0.35])
    assert measure(unit, 0, serial_ee_true=facing)["serial_ee_valid"][0] == 1
    out = measure(unit, DT_NS, serial_ee_true=away)
    assert out["serial_ee_valid"][0] == 0 and out["serial_ee_used"][0] == 0


def test_bad_targets_and_blind_layout_are_rejected():
    with pytest.raises(ValueError, match="at least 3"):
        ReflectorTarget("t", ((0, 0, 0), (0.1, 0, 0)))
    with pytest.raises(ValueError, match="collinear"):
        ReflectorTarget("t", ((0, 0, 0), (0.1, 0, 0), (0.2, 1e-5, 0), (0.3, 0, 0)))
    with pytest.raises(ValueError, match="sees nothing"):
        CTrackSensor(
            [default_target("serial_ee")],
            placement=SensorPlacement(position=(1.0, -2.8, 1.8), look_at=(1.0, -5.0, 1.8)),
        )
    with pytest.raises(ValueError, match="no default reflector layout"):
        PhotogrammetryUnit("c", targets=["mandrel"])
    with pytest.raises(ValueError, match="pixel_noise"):
        CameraConfig(pixel_noise=-1.0)


def test_same_seed_same_numbers_and_state_restore():
    def series(seed, n=5):
        unit = make_unit(["serial_ee"], seed=seed)
        unit.set_inputs({"serial_ee_true": POSE})
        unit.start()
        outs = [unit.get_outputs()["serial_ee_pose"]]
        for k in range(n):
            unit.do_step(k * DT_NS, DT_NS)
            outs.append(unit.get_outputs()["serial_ee_pose"])
        return np.array(outs), unit

    a, unit = series(4)
    b, _ = series(4)
    c, _ = series(5)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 0
    np.testing.assert_array_equal(a[0], a[1])  # start() does not advance the noise stream
    assert np.abs(a[1] - a[2]).max() > 0
    state = unit.save_state()
    unit.do_step(9 * DT_NS, DT_NS)
    first = unit.get_outputs()["serial_ee_pose"]
    unit.restore_state(state)
    unit.do_step(9 * DT_NS, DT_NS)
    np.testing.assert_array_equal(unit.get_outputs()["serial_ee_pose"], first)


# --- Reference: the frame computed target by target, as before batching -----------------------
# DLT by one SVD per point, Gauss-Newton re-projecting per step, one Kabsch SVD per target; the
# noise is drawn block by block. The batched CTrackSensor.measure must give the same numbers.


def reference_project(camera, points_s):
    d = points_s[None, :, :] - camera.centres[:, None, :]
    pc = np.einsum("jki,jnk->jni", camera.rotations, d)
    f, (w, h) = camera.config.focal_px, camera.config.image_size
    z = np.where(np.abs(pc[..., 2]) < 1e-12, 1e-12, pc[..., 2])
    return pc, np.stack([f * pc[..., 0] / z + w / 2.0, f * pc[..., 1] / z + h / 2.0], axis=-1)


def reference_triangulate(camera, uv):
    m = camera.projections
    rows = []
    for j in range(2):
        rows.append(uv[j, :, 0:1] * m[j, 2] - m[j, 0])
        rows.append(uv[j, :, 1:2] * m[j, 2] - m[j, 1])
    a = np.stack(rows, axis=1)
    a /= np.linalg.norm(a, axis=2, keepdims=True)
    xh = np.linalg.svd(a)[2][:, -1, :]
    points = xh[:, :3] / xh[:, 3:4]
    f = camera.config.focal_px
    for _ in range(2 if camera.config.refine else 0):
        pc, proj = reference_project(camera, points)
        z = pc[..., 2]
        res = (proj - uv).transpose(1, 0, 2).reshape(-1, 4)
        jac_c = np.zeros(pc.shape[:2] + (2, 3))
        jac_c[..., 0, 0] = jac_c[..., 1, 1] = f / z
        jac_c[..., 0, 2] = -f * pc[..., 0] / z**2
        jac_c[..., 1, 2] = -f * pc[..., 1] / z**2
        jac = np.einsum("jnak,jik->jnai", jac_c, camera.rotations)
        jac = jac.transpose(1, 0, 2, 3).reshape(-1, 4, 3)
        jtj = np.einsum("nai,naj->nij", jac, jac)
        jtr = np.einsum("nai,na->ni", jac, res)
        points = points - np.linalg.solve(jtj, jtr[..., None])[..., 0]
    return points


def reference_fit(model, measured):
    mc, sc = model.mean(axis=0), measured.mean(axis=0)
    u, _, vt = np.linalg.svd((model - mc).T @ (measured - sc))
    d = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    r = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    t = np.eye(4)
    t[:3, :3], t[:3, 3] = r, sc - r @ mc
    return t


def reference_usable(sensor, target, t_sb, hidden):
    camera, cfg = sensor.camera, sensor.camera.config
    pts = target.array @ t_sb[:3, :3].T + t_sb[:3, 3]
    pc, uv = reference_project(camera, pts)
    (w, h), (lo, hi) = cfg.image_size, cfg.volume_depth
    in_image = (uv[..., 0] >= 0) & (uv[..., 0] <= w) & (uv[..., 1] >= 0) & (uv[..., 1] <= h)
    x, y, z = pts.T
    in_volume = (
        (np.abs(x) <= cfg.volume_width / 2) & (np.abs(y) <= cfg.volume_height / 2) & (z >= lo)
    ) & (z <= hi)
    mask = np.all((pc[..., 2] > cfg.near) & in_image & in_volume, axis=0)
    if target.normals is not None:
        to_cam = camera.centres[:, None, :] - pts[None, :, :]
        cos = np.einsum("nk,jnk->jn", target.normal_array @ t_sb[:3, :3].T, to_cam)
        mask &= np.all(cos / np.linalg.norm(to_cam, axis=2) >= np.cos(target.max_incidence), 0)
    if hidden is not None:
        mask &= ~(np.asarray(hidden, dtype=float) > 0.5)
    return mask


def reference_measure(sensor, true_poses, rng, pixel_noise=None, hidden=None):
    """{name: (4x4 transform or None, n_used)} for one frame, target by target."""
    camera, hidden = sensor.camera, hidden or {}
    sigma = camera.config.pixel_noise if pixel_noise is None else pixel_noise
    frames = {}
    for name, target in sensor.targets.items():
        noise = rng.standard_normal((2, target.size, 2)) * sigma
        t_sb = sensor.sensor_from_world @ pose_to_transform(np.asarray(true_poses[name], float))
        used = reference_usable(sensor, target, t_sb, hidden.get(name))
        model = target.array[used]
        if len(model) < 3 or line_spread(model) < COLLINEAR_TOL:
            frames[name] = (None, int(used.sum()))
            continue
        uv = reference_project(camera, model @ t_sb[:3, :3].T + t_sb[:3, 3])[1]
        measured = reference_triangulate(camera, uv + noise[:, used, :])
        frames[name] = (reference_fit(model, measured), len(model))
    return frames


def random_cell_pose(rng):
    """A pose anywhere around the cell: some targets fully seen, some partly, some not at all."""
    return np.concatenate(
        [rng.uniform([0.0, -1.0, 0.0], [2.0, 1.0, 1.6]), rng.uniform(-0.6, 0.6, 3)]
    )


@pytest.mark.parametrize("refine", [True, False])
def test_batched_frame_equals_per_target_reference(refine):
    """Same visibility, same counts, same noise stream and the same poses to 1e-12 (m and rotation
    entries) as the per-target implementation, at the default and 4x the default pixel noise.

    Arithmetic order differs (batched products, the DLT by normal equations instead of an SVD),
    so equality is to round-off, not bitwise."""
    pts = default_target("serial_ee").points
    facing = ReflectorTarget("serial_ee", pts, tuple((0.0, 0.0, 1.0) for _ in pts))
    targets = [facing, default_target("platform"), default_target("base")]
    sensor = CTrackSensor(targets, CameraConfig(refine=refine))
    poses_rng, rng_new, rng_ref = (np.random.default_rng(s) for s in (11, 12, 12))
    kinds, worst = set(), 0.0
    for k in range(120):
        poses = {t.name: random_cell_pose(poses_rng) for t in targets}
        hidden = {"platform": (poses_rng.uniform(size=12) < 0.4).astype(float)} if k % 4 else None
        sigma = (0.05, 0.2)[k % 2]
        new = sensor.measure(poses, rng_new, sigma, hidden)
        ref = reference_measure(sensor, poses, rng_ref, sigma, hidden)
        assert rng_new.bit_generator.state == rng_ref.bit_generator.state
        for t in targets:
            (t_ref, n_ref), frame = ref[t.name], new[t.name]
            assert frame.n_used == n_ref and frame.valid == (t_ref is not None), (k, t.name)
            kinds.add("invalid" if t_ref is None else "full" if n_ref == t.size else "partial")
            if t_ref is not None:
                worst = max(worst, np.abs(frame.transform - t_ref).max())
    assert kinds == {"invalid", "full", "partial"}
    assert worst < 1e-12, worst


@pytest.mark.parametrize("refine", [True, False])
def test_triangulation_equals_svd_dlt(refine):
    """Normal-equation DLT (+ Gauss-Newton) = the per-point SVD solution; exact without noise."""
    camera = CTrackSensor([default_target("base")], CameraConfig(refine=refine)).camera
    rng = np.random.default_rng(3)
    points = rng.uniform([-0.9, -0.7, 1.7], [0.9, 0.7, 4.1], (200, 3))
    uv = camera.project(points)
    np.testing.assert_allclose(camera.triangulate(uv), points, atol=1e-9)
    for sigma in (0.05, 0.2):
        noisy = uv + rng.standard_normal(uv.shape) * sigma
        est = camera.triangulate(noisy)
        np.testing.assert_allclose(est, reference_triangulate(camera, noisy), rtol=0, atol=1e-12)
        assert np.abs(est - points).max() > 1e-6  # the noise did move the points


def test_fit_rigid_batch_recovers_known_transforms_and_equals_per_set_fits():
    rng = np.random.default_rng(4)
    models = [default_target(n).array for n in ("serial_ee", "platform", "base")]
    truths = [pose_to_transform(random_pose(rng, np.array([0.0, 0.0, 3.0]))) for _ in models]
    exact = [m @ t[:3, :3].T + t[:3, 3] for m, t in zip(models, truths, strict=True)]
    noisy = [p + rng.normal(0.0, 1e-3, p.shape) for p in exact]
    counts = [len(m) for m in models]
    stacked = np.concatenate(models)
    fits = fit_rigid_batch(stacked, np.concatenate(exact), counts)
    np.testing.assert_allclose(fits, np.array(truths), atol=1e-12)
    fits = fit_rigid_batch(stacked, np.concatenate(noisy), counts)
    for fit, m, p in zip(fits, models, noisy, strict=True):
        np.testing.assert_allclose(fit, reference_fit(m, p), atol=1e-12)
        np.testing.assert_allclose(fit_rigid(m, p), fit, atol=1e-15)
        assert np.linalg.det(fit[:3, :3]) == pytest.approx(1.0)  # base: planar, no reflection
