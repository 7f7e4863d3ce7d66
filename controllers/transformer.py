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
from dataclasses import dataclass
from typing import Annotated

import casadi as ca
import numpy as np

from afp_cell import builtin_pid
from afp_cell.mandrel import YMandrel
from afp_cell.rss_geometry import RSSGeometry
from afp_cell.rss_statics import static_crank_torques
from controllers.build_options import build_options
from controllers.layout import Field, Layout
from controllers.parallel_dynamics import ParallelDynamics
from controllers.spec import StepFunction
from cosim.kind import Bound, Length, option

INPUTS = Layout(
    "rss_transformer input",
    (
        Field("force", 6, "", "task-space force F of the controller [N, N m]"),
        Field("theta", 6, "rad", "measured crank angles"),
    ),
)
OUTPUTS = Layout(
    "rss_transformer output",
    (
        Field("theta_d", 6, "rad", "desired crank angles for the built-in PID"),
        Field("tau", 6, "N.m", "external crank torques tau_ex = J_inv^-T F"),
        Field("pose", 6, "", "forward kinematics of theta [m, rad]"),
    ),
)
PARAMETERS = Layout(
    "rss_transformer parameter",
    (
        Field("dt", 1, "s", "plant (built-in PID) step h", 0.001),
        Field("kp", 6, "N.m/rad", "built-in PID proportional gains (eq. 5.48)", builtin_pid.KP),
        Field("ki", 6, "N.m/(rad.s)", "built-in PID integral gains", builtin_pid.KI),
        Field("kd", 6, "N.m.s/rad", "built-in PID derivative gains", builtin_pid.KD),
        Field("tau_i0", 6, "N.m", "integral torque the built-in PID starts with (its preload)"),
        Field("pose0", 6, "", "initial pose guess of the forward kinematics [m, rad]"),
    ),
)
STATE = Layout(
    "rss_transformer state",
    (
        Field("started", 1, "", "1 after the first sample"),
        Field("integral", 6, "N.m", "the built-in PID's integral torque J"),
        Field("e_prev", 6, "rad", "crank error of the previous sample"),
        Field("pose", 6, "", "forward-kinematics pose, warm start of the next sample"),
    ),
)


def holding_torque(pose0: Sequence[float] | np.ndarray) -> np.ndarray:
    """The plant's PID preload at pose0 (static crank torques of the cell, stage at 0)."""
    return static_crank_torques(RSSGeometry(), YMandrel(), np.asarray(pose0, float))


def make_transformer(
    pose0: Sequence[float] | None = None, newton: int = 2, **overrides: object
) -> StepFunction:
    """Eq. 5.49 as a StepFunction at the plant step; defaults = the plant's PID gains, and the
    PID preload and FK start at `pose0` (default home)."""
    pose = RSSGeometry().home_pose() if pose0 is None else np.asarray(pose0, float)
    values = PARAMETERS.resolve(overrides, {"tau_i0": holding_torque(pose), "pose0": pose})
    # (tau_i0 and pose0 have no table default: they follow `pose0`)
    dyn = ParallelDynamics()
    u, xi, p = INPUTS.symbol("u"), STATE.symbol("xi"), PARAMETERS.symbol("p")
    inp, st, par = INPUTS.split(u), STATE.split(xi), PARAMETERS.split(p)
    theta, h, kp, ki, kd = inp["theta"], par["dt"], par["kp"], par["ki"], par["kd"]
    started = st["started"] > 0.5
    x = ca.if_else(started, st["pose"], par["pose0"])
    for _ in range(int(newton)):
        x = x + ca.solve(dyn.inverse_jacobian(x), theta - dyn.ik(x))
    tau = dyn.crank_torques(x, inp["force"])
    integral = ca.if_else(started, st["integral"], par["tau_i0"])
    e_first = (tau - integral) / (kp + ki * h)
    e_next = (tau - integral + kd * st["e_prev"] / h) / (kp + ki * h + kd / h)
    e = ca.if_else(started, e_next, e_first)
    y = OUTPUTS.compose(theta_d=theta + e, tau=tau, pose=x)
    xi_next = STATE.compose(started=1.0, integral=integral + ki * h * e, e_prev=e, pose=x)
    fun = ca.Function(
        "rss_transformer", [u, xi, p], [y, xi_next], ["u", "xi", "p"], ["y", "xi_next"]
    )
    return StepFunction.from_layouts(
        "rss_transformer",
        "torque-to-position transformer of the 6-RSS robot (eq. 5.49)",
        fun,
        inputs=INPUTS,
        outputs=OUTPUTS,
        parameters=PARAMETERS,
        state=STATE,
        values=values,
    )


@dataclass(frozen=True)
class TransformerOptions:
    """The transformer's own build options beside its parameter defaults."""

    pose0: Annotated[tuple[float, ...], Length(6)] = option(
        None, "start pose [m, rad]: tau_i0 is the built-in PID's preload there (default home)"
    )
    newton: Annotated[int, Bound(ge=1)] = option(
        None, "Newton iterations of the forward kinematics per sample (default 2)"
    )


BUILD_OPTIONS = build_options("rss_transformer", PARAMETERS, TransformerOptions)
