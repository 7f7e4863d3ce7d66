"""The dynamics of a simulated drive: one axis (the rotary stage) with its built-in PID.

    J w' = tau - b w,   q' = w                         inertia + viscous friction
    tau  = kp e + ki I + kd (e - e_prev) / dt          eq. 5.48, discrete as controllers/pid.py
    I   += dt e,  e = q_d - q,  tau clipped to +-tau_max

Position mode runs the PID on q_d; torque mode applies the commanded torque; hold latches
q_d = q when it starts (a drive's safe state). Between samples the torque is held (zero-order
hold) and the linear axis is integrated exactly, so a torque step has the closed form
q(t) = (tau/b) (t - (J/b)(1 - exp(-b t / J))) the tests check. Pure Python: one step is a few
microseconds, well inside the ECU's 1 ms period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cosim.hil.codecs import MODE_HOLD, MODE_POSITION, MODE_TORQUE


@dataclass
class DriveParams:
    """One axis; the defaults are a small rotary stage (AGR75-like: J in kg m^2)."""

    inertia: float = 0.01  # J, kg m^2
    damping: float = 0.05  # b, N m s / rad
    kp: float = 40.0  # N m / rad
    ki: float = 20.0  # N m / (rad s)
    kd: float = 2.0  # N m s / rad
    tau_max: float = 20.0  # N m
    q0: float = 0.0  # rad


class Drive:
    """State and one step of the axis; `step(dt, mode, value)` returns (q, w, tau)."""

    def __init__(self, p: DriveParams):
        self.p = p
        self.q, self.w = p.q0, 0.0
        self.integral = 0.0
        self.e_prev: float | None = None
        self.hold_at: float | None = None
        self.tau = 0.0

    def torque(self, dt: float, mode: int, value: float) -> float:
        """The torque of this sample for a command (mode, value), updating the PID state."""
        p = self.p
        if mode == MODE_TORQUE:
            self.hold_at, self.e_prev = None, None
            return max(-p.tau_max, min(p.tau_max, value))
        if mode == MODE_HOLD:
            if self.hold_at is None:
                self.hold_at = self.q
            target = self.hold_at
        elif mode == MODE_POSITION:
            self.hold_at, target = None, value
        else:
            raise ValueError(f"unknown drive mode {mode}")
        e = target - self.q
        e_last = e if self.e_prev is None else self.e_prev
        tau = p.kp * e + p.ki * self.integral + p.kd * (e - e_last) / dt
        self.integral += dt * e
        self.e_prev = e
        return max(-p.tau_max, min(p.tau_max, tau))

    def step(self, dt: float, mode: int, value: float) -> tuple[float, float, float]:
        """Advance by dt with the torque held over the step (exact for this linear axis)."""
        tau = self.torque(dt, mode, value)
        j, b = self.p.inertia, self.p.damping
        a = b / j
        decay = math.exp(-a * dt)
        w_inf = tau / b
        self.q += w_inf * dt + (self.w - w_inf) * (1.0 - decay) / a
        self.w = w_inf + (self.w - w_inf) * decay
        self.tau = tau
        return self.q, self.w, tau
