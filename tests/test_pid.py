"""The discrete PID step function against a direct transcription of its difference equation."""

from __future__ import annotations

import numpy as np

from controllers.pid import make_pid
from controllers.spec import pack, unpack


def test_pid_matches_its_difference_equation():
    rng = np.random.default_rng(3)
    gains = {"kp": [2.0, 0.5, 1.0], "ki": [1.0, 3.0, 0.0], "kd": [0.1, 0.0, 0.2], "dt": 0.01}
    pid = make_pid(3, u_max=5.0, **gains)
    p = pack(pid.parameters, gains | {"u_max": 5.0})
    xi = np.array(pid.initial_state)
    kp, ki, kd = (np.array(gains[k]) for k in ("kp", "ki", "kd"))
    integral, e_prev = np.zeros(3), None
    for _ in range(200):
        r, y = rng.normal(size=3), rng.normal(size=3)
        out, xi = pid.evaluate(np.concatenate([r, y]), xi, p)
        e = r - y
        d = np.zeros(3) if e_prev is None else (e - e_prev) / 0.01
        expected = np.clip(kp * e + ki * integral + kd * d, -5.0, 5.0)
        np.testing.assert_allclose(unpack(pid.outputs, out)["u"], expected, rtol=1e-13, atol=1e-13)
        integral, e_prev = integral + 0.01 * e, e


def test_pi_loop_removes_a_constant_disturbance():
    """PI on x' = u + d (d = -1): the integral term settles at u = -d, error -> 0."""
    pid = make_pid(1, kp=5.0, ki=20.0, dt=0.001)
    p, xi, x = pid.default_parameters(), np.array(pid.initial_state), 0.0
    for _ in range(10000):  # poles of s^2 + 5 s + 20: decay 2.5 1/s, 10 s -> e^-25
        out, xi = pid.evaluate(np.array([1.0, x]), xi, p)
        x += 0.001 * (out[0] - 1.0)
    assert abs(1.0 - x) < 1e-6 and abs(out[0] - 1.0) < 1e-5
