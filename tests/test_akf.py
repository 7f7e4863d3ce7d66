"""Adaptive Kalman filter (controllers/akf.py) against an independent reference and the sensor.

The moving trajectories are smooth motions of the serial robot's AFP-head target measured by
the photogrammetry model (plant_exudyn/ctrack.py); S comes from static measurements of the same
sensor model, which is how the thesis sets it (section 3.5, [99]).
"""

from __future__ import annotations

import numpy as np
import pytest
from akf_reference import AkfReference, myers_tapley

from afp_cell.poses import pose_to_transform, transform_to_pose, wrap_angle
from controllers.akf import DT, Q0_DIAG, S_DIAG, make_akf
from controllers.spec import pack
from plant_exudyn.ctrack import CTrackSensor
from plant_exudyn.reflectors import default_target

T_CHANGE = 8.0  # s, the moment the motion speeds up


def motion(t: float, alpha0: float = 0.2, alpha_rate: float = 0.0) -> np.ndarray:
    """Smooth AFP-head motion in the world: 10 mm/s along x, speeding up to 50 mm/s at 8 s
    (logistic speed profile, 0.05 s time constant), slow small oscillations elsewhere."""
    v1, v2, tau = 0.01, 0.05, 0.05
    x = v1 * t + (v2 - v1) * tau * np.log1p(np.exp((t - T_CHANGE) / tau))
    return np.array(
        [
            0.5 + x,
            -0.2 + 0.01 * np.sin(0.2 * t),
            0.9 + 0.01 * np.sin(0.15 * t),
            alpha0 + alpha_rate * t + 0.02 * np.sin(0.25 * t),
            0.01 * np.sin(0.2 * t),
            -0.1 + 0.01 * np.cos(0.2 * t),
        ]
    )


@pytest.fixture(scope="module")
def sensor() -> CTrackSensor:
    return CTrackSensor([default_target("serial_ee")])


def record(sensor, duration, seed=3, **kw):
    """(truth, measured) poses in the sensor frame, one row per 29 Hz sample."""
    rng = np.random.default_rng(seed)
    truth, meas = [], []
    for t in np.arange(0.0, duration, DT):
        w = motion(t, **kw)
        truth.append(transform_to_pose(sensor.sensor_from_world @ pose_to_transform(w)))
        frame = sensor.measure({"serial_ee": w}, rng)["serial_ee"]
        meas.append(transform_to_pose(frame.transform))
    return np.array(truth), np.array(meas)


@pytest.fixture(scope="module")
def static_s(sensor) -> np.ndarray:
    """S from the residual variance of 200 static measurements (thesis section 3.5)."""
    rng = np.random.default_rng(11)
    w = motion(0.0)
    poses = [
        transform_to_pose(sensor.measure({"serial_ee": w}, rng)["serial_ee"].transform)
        for _ in range(200)
    ]
    return np.var(np.array(poses), axis=0)


def tuned(s_diag, window=20, q_rule="recursion"):
    """The AKF with S = s_diag and Q0 scaled per axis like S relative to the thesis values."""
    scale = np.asarray(s_diag) / np.array(S_DIAG)
    q0 = np.array(Q0_DIAG) * np.tile(scale, 2)
    p0 = np.concatenate([s_diag, [1e-6] * 3, [3e-4] * 3])
    step = make_akf(window=window, s_diag=s_diag, q0_diag=q0, p0_diag=p0, q_rule=q_rule)
    ref = AkfReference(window, DT, s_diag, q0, p0, q_rule)
    return step, ref


def run(step, zs, valid=None):
    p = step.default_parameters()
    xi = np.array(step.initial_state)
    ys = []
    for k, z in enumerate(zs):
        v = 1.0 if valid is None else float(valid[k])
        y, xi = step.evaluate(np.concatenate([z, [v]]), xi, p)
        ys.append(y)
    return np.array(ys)


def pose_error(a, b):
    d = a - b
    d[:, 3:] = wrap_angle(d[:, 3:])
    return d


def test_default_build_is_dense_and_moderate():
    step = make_akf()
    assert step.n_u == 7 and step.n_y == 24 and step.parameters[0].name == "dt"
    assert step.parameters[0].start == (DT,)
    assert step.n_x < 1000
    with pytest.raises(ValueError, match="window"):
        make_akf(window=1)
    with pytest.raises(ValueError, match="q_rule"):
        make_akf(q_rule="clip")


@pytest.mark.parametrize("which", ["thesis", "static", "estimate"])
def test_agrees_with_numpy_reference(sensor, static_s, which):
    truth, meas = record(sensor, 6.0)
    valid = np.ones(len(meas))
    valid[[0, 1, 40, 41, 42, 100]] = 0.0  # late start and dropped frames
    if which == "thesis":
        step = make_akf()
        ref = AkfReference(20, DT, S_DIAG, Q0_DIAG, step.parameters[3].start)
    else:
        step, ref = tuned(static_s, q_rule="recursion" if which == "static" else "estimate")
    ys = run(step, meas, valid)
    ry = np.array([np.concatenate(ref.step(z, v > 0.5)) for z, v in zip(meas, valid, strict=True)])
    np.testing.assert_allclose(ys[:, :12], ry[:, :12], rtol=0, atol=1e-12)
    # Q is a difference of nearly equal sums: where it crosses zero only its scale is accurate
    scale = np.max(np.abs(ry[:, 12:]), axis=0)
    np.testing.assert_allclose(ys[:, 12:] / scale, ry[:, 12:] / scale, rtol=1e-9, atol=1e-9)
    # Q really adapts (the printed eq. 3.12 would leave it at Q0 forever).
    assert (
        np.max(
            np.abs(ys[-1, 12:] / np.array(Q0_DIAG if which == "thesis" else ref.q0.diagonal()) - 1)
        )
        > 0.1
    )


def test_recursion_equals_windowed_myers_tapley_estimate():
    """Eq. 3.15 is the sliding form of the batch estimate: check it on random data."""
    rng = np.random.default_rng(5)
    n = 6
    zetas = [rng.standard_normal(12) for _ in range(30)]
    deltas = [np.diag(rng.uniform(-1, 1, 12)) for _ in range(30)]
    q = myers_tapley(zetas[:n], deltas[:n])
    zbar = np.mean(zetas[:n], axis=0)
    for k in range(n, 30):
        zk, zo, dk, do = zetas[k], zetas[k - n], deltas[k], deltas[k - n]
        zbar = zbar + (zk - zo) / n
        q = q + (
            np.outer(zk - zbar, zk - zbar)
            - np.outer(zo - zbar, zo - zbar)
            + (n - 1) / n * (do - dk)
            + np.outer(zk - zo, zk - zo) / n
        ) / (n - 1)
        np.testing.assert_allclose(
            q, myers_tapley(zetas[k - n + 1 : k + 1], deltas[k - n + 1 : k + 1]), atol=1e-12
        )


def test_filter_reduces_noise_on_moving_trajectory(sensor, static_s):
    truth, meas = record(sensor, 16.0)
    step, _ = tuned(static_s)
    ys = run(step, meas)
    skip = slice(30, None)  # first second: start-up transient
    raw, flt = pose_error(meas, truth)[skip], pose_error(ys[:, :6], truth)[skip]
    factor = np.sqrt(np.mean(flt**2, axis=0) / np.mean(raw**2, axis=0))
    pos = np.sqrt(np.mean(np.sum(flt[:, :3] ** 2, 1)) / np.mean(np.sum(raw[:, :3] ** 2, 1)))
    ang = np.sqrt(np.mean(np.sum(flt[:, 3:] ** 2, 1)) / np.mean(np.sum(raw[:, 3:] ** 2, 1)))
    print(
        "RMSE factor per axis",
        np.round(factor, 3),
        "position",
        round(pos, 3),
        "angle",
        round(ang, 3),
    )
    assert np.all(factor < 1.0), factor  # no axis made worse
    # Required: at least 1/5 of the RMS error removed in position and in orientation. This
    # motion has a near step in speed (40 mm/s within ~0.2 s) and the default |Q| rule
    # ('recursion') keeps every rectification, so Q ratchets up at start-up and at the step;
    # the smooth layup pass of tests/test_sensor_akf.py is where the reachable factors (and
    # why one half is not reachable on every axis) are stated.
    assert pos <= 0.8 and ang <= 0.8, (pos, ang)


def test_q_grows_after_speed_change(sensor, static_s):
    truth, meas = record(sensor, 11.0)
    step, _ = tuned(static_s)
    q = run(step, meas)[:, 12:]
    k = int(T_CHANGE / DT)
    before = q[k - 90 : k - 10].mean(axis=0)
    after = q[k : k + 45].max(axis=0)
    # the motion speeds up along x_s: its pose and rate variances both rise
    assert after[0] > 2.0 * before[0] and after[6] > 2.0 * before[6], (before, after)


def test_invalid_samples_predict_only(sensor, static_s):
    truth, meas = record(sensor, 4.0)
    step, _ = tuned(static_s)
    p = step.default_parameters()
    xi = np.array(step.initial_state)
    for z in meas[:60]:
        y, xi = step.evaluate(np.concatenate([z, [1.0]]), xi, p)
    for _ in range(3):
        y_next, xi = step.evaluate(np.concatenate([meas[60] + 1.0, [0.0]]), xi, p)
        expect = y[:6] + DT * y[6:12]
        np.testing.assert_allclose(y_next[:6], expect, atol=1e-12)  # x_k = A x_{k-1}
        np.testing.assert_array_equal(y_next[6:12], y[6:12])
        np.testing.assert_array_equal(y_next[12:], y[12:])  # no adaptation without data
        y = y_next


def test_waits_for_first_valid_measurement():
    step = make_akf()
    p = pack(step.parameters, {})
    xi = np.array(step.initial_state)
    z = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
    y, xi = step.evaluate(np.concatenate([z, [0.0]]), xi, p)
    np.testing.assert_array_equal(y[:12], np.zeros(12))
    y, xi = step.evaluate(np.concatenate([z, [1.0]]), xi, p)
    np.testing.assert_allclose(y[:6], z, atol=1e-15)
    np.testing.assert_array_equal(y[6:12], np.zeros(6))


def test_angle_wrap_crossing_pi(sensor, static_s):
    """alpha runs through +pi to -pi; the filter follows without a 2 pi transient."""
    truth, meas = record(sensor, 6.0, alpha0=np.pi - 0.25, alpha_rate=0.1)
    assert np.any(np.diff(np.sign(truth[:, 3])) != 0) and np.max(np.abs(truth[:, 3])) > 3.1
    step, ref = tuned(static_s)
    ys = run(step, meas)
    err = pose_error(ys[:, :6], truth)
    raw = pose_error(meas, truth)
    assert np.max(np.abs(err[30:, 3:])) < 3.0 * np.max(np.abs(raw[:, 3:]))
    assert np.all(ys[:, 3:6] >= -np.pi) and np.all(ys[:, 3:6] < np.pi)
    ry = np.array([np.concatenate(ref.step(z, True)) for z in meas])
    np.testing.assert_allclose(ys[:, :12], ry[:, :12], atol=1e-12)
