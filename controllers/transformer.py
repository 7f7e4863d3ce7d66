"""Torque-to-position transformer of the 6-RSS robot (thesis 5.6.2, eq. 5.49).

    theta_d = (kp + ki p^-1 + kd p)^-1 tau_ex + theta                            (eq. 5.49)

The robot accepts only desired crank angles, which its built-in PID (eq. 5.48) turns into
torques. The transformer inverts that PID so the built-in controller produces the external
torque tau_ex. It inverts the PID's DISCRETE form, the one of
plant_exudyn.parallel_robot.JointPid at the plant step h = dt:

    e_k = theta_d - theta_k,  J_k = J_(k-1) + ki h e_k,  D_k = (e_k - e_(k-1)) / h (0 at k = 0)
    tau_k = kp e_k + J_k + kd D_k

(J = ki times the PID's integral, in N m), so solving for e_k,

    e_k = (tau_ex - J_(k-1) + kd e_(k-1) / h) / (kp + ki h + kd / h)     (k > 0)
    e_0 = (tau_ex - J_(-1)) / (kp + ki h),   theta_d = theta_k + e_k.

The inversion is exact (to rounding) when the transformer runs at the plant step, sees the
crank angles theta_k the PID uses, and starts from the PID's integral: the plant preloads its
integral with the static holding torque at pose0 (`tau_i0`; `make_transformer(pose0=...)`
computes it). The recursion in e is stable: its pole kd / (kp h + ki h^2 + kd) is < 1.

Where the task force becomes crank torques: HERE, at the joint rate, not in the 29 Hz
controller. tau_ex = J_inv(X)^-T F with X the forward kinematics of the measured cranks
(Newton on the closed-form IK, warm-started from the previous step's X, `newton` iterations
per step). Reason: held CRANK torques make the loaded mechanism unstable between samples (the
task force J_inv(X)^T tau changes as X moves; linearised at [0, 0, 0.118, 0, 0, 0] this gives
real poles up to 16.5 1/s, yaw the worst: e^(16.5 T) = 1.8 per 34.483 ms sample), while a
held TASK force leaves only the mild gravity poles of G(X) (<= 5 1/s), which the 29 Hz loop
handles. State xi = [k > 0 flag, J (6), e_prev (6), X (6)].
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from controllers.spec import StepFunction, parameter_ports
from cosim.unit import Port


def holding_torque(pose0: Sequence[float]) -> np.ndarray:
    """The plant's PID preload at pose0 (static crank torques of the true model, stage at 0)."""
    from plant_exudyn.mandrel import YMandrel
    from plant_exudyn.parallel_robot import static_crank_torques
    from plant_exudyn.rss_geometry import RSSGeometry

    return static_crank_torques(RSSGeometry(), YMandrel(), np.asarray(pose0, float))


def make_transformer(
    pose0: Sequence[float] | None = None, newton: int = 2, **overrides: object
) -> StepFunction:
    """Eq. 5.49 as a StepFunction at the plant step; defaults = the plant's PID gains, and the
    PID preload and FK start at `pose0` (default home)."""
    from plant_exudyn.parallel_robot import DEFAULT_KD, DEFAULT_KI, DEFAULT_KP
    from plant_exudyn.rss_geometry import RSSGeometry

    pose = RSSGeometry().home_pose() if pose0 is None else np.asarray(pose0, float)
    defaults: dict[str, object] = {
        "dt": 0.001,
        "kp": DEFAULT_KP,
        "ki": DEFAULT_KI,
        "kd": DEFAULT_KD,
        "tau_i0": holding_torque(pose),
        "pose0": pose,
    }
    unknown = set(overrides) - set(defaults)
    if unknown:
        raise KeyError(
            f"unknown transformer parameter(s) {sorted(unknown)}; known: {sorted(defaults)}"
        )
    defaults.update(overrides)
    from controllers.parallel_dynamics import ParallelDynamics

    dyn = ParallelDynamics()
    u, xi, p = ca.SX.sym("u", 12), ca.SX.sym("xi", 19), ca.SX.sym("p", 31)
    force, theta = u[0:6], u[6:12]
    h, kp, ki, kd, tau_i0, pose0 = p[0], p[1:7], p[7:13], p[13:19], p[19:25], p[25:31]
    started = xi[0] > 0.5
    x = ca.if_else(started, xi[13:19], pose0)
    for _ in range(int(newton)):
        x = x + ca.solve(dyn.inverse_jacobian(x), theta - dyn.ik(x))
    tau = dyn.crank_torques(x, force)
    integral = ca.if_else(started, xi[1:7], tau_i0)
    e_prev = xi[7:13]
    e_first = (tau - integral) / (kp + ki * h)
    e_next = (tau - integral + kd * e_prev / h) / (kp + ki * h + kd / h)
    e = ca.if_else(started, e_next, e_first)
    y = ca.vertcat(theta + e, tau, x)
    xi_next = ca.vertcat(1.0, integral + ki * h * e, e, x)
    fun = ca.Function(
        "rss_transformer", [u, xi, p], [y, xi_next], ["u", "xi", "p"], ["y", "xi_next"]
    )
    meta = {
        "dt": (1, "s", "plant (built-in PID) step h"),
        "kp": (6, "N.m/rad", "built-in PID proportional gains (eq. 5.48)"),
        "ki": (6, "N.m/(rad.s)", "built-in PID integral gains"),
        "kd": (6, "N.m.s/rad", "built-in PID derivative gains"),
        "tau_i0": (6, "N.m", "integral torque the built-in PID starts with (its preload)"),
        "pose0": (6, "", "initial pose guess of the forward kinematics [m, rad]"),
    }
    parameters = parameter_ports(meta, defaults)
    return StepFunction(
        name="rss_transformer",
        description="torque-to-position transformer of the 6-RSS robot (eq. 5.49)",
        function=fun,
        inputs=(
            Port("force", 6, "", "task-space force F of the controller [N, N m]"),
            Port("theta", 6, "rad", "measured crank angles"),
        ),
        outputs=(
            Port("theta_d", 6, "rad", "desired crank angles for the built-in PID"),
            Port("tau", 6, "N.m", "external crank torques tau_ex = J_inv^-T F"),
            Port("pose", 6, "", "forward kinematics of theta [m, rad]"),
        ),
        parameters=parameters,
        initial_state=(0.0,) * 19,
    )
