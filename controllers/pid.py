"""Discrete PID on a vector of channels (the form of eq. 5.48, per channel).

    e_k = r_k - y_k
    u_k = kp e_k + ki I_k + kd (e_k - e_{k-1}) / dt,   clipped to +-u_max
    I_{k+1} = I_k + dt e_k                            (forward Euler, as the SMC's integral)

The derivative acts on the error, as eq. 5.48 writes it; at the first sample e_{-1} = e_0 (no
derivative kick). A general joint/axis controller, and the cheapest controller FMU of the
registry (used by the master-versus-libcosim benchmark).
"""

from __future__ import annotations

import casadi as ca

from controllers.spec import StepFunction, parameter_ports
from cosim.unit import Port


def make_pid(size: int = 6, **overrides: object) -> StepFunction:
    """A `size`-channel PID; overrides replace parameter defaults (kp, ki, kd, u_max, dt)."""
    defaults: dict[str, object] = {"dt": 0.001, "kp": 1.0, "ki": 0.0, "kd": 0.0, "u_max": 1e9}
    unknown = set(overrides) - set(defaults)
    if unknown:
        raise KeyError(f"unknown PID parameter(s) {sorted(unknown)}; known: {sorted(defaults)}")
    defaults.update(overrides)
    n = int(size)
    meta = {
        "dt": (1, "s", "sample period"),
        "kp": (n, "", "proportional gain"),
        "ki": (n, "1/s", "integral gain"),
        "kd": (n, "s", "derivative gain"),
        "u_max": (n, "", "output saturation"),
    }
    parameters = parameter_ports(meta, defaults)
    u, xi, p = ca.SX.sym("u", 2 * n), ca.SX.sym("xi", 2 * n + 1), ca.SX.sym("p", 1 + 4 * n)
    r, y = u[:n], u[n:]
    integral, e_prev, started = xi[:n], xi[n : 2 * n], xi[2 * n]
    dt, kp, ki, kd, u_max = (
        p[0],
        p[1 : 1 + n],
        p[1 + n : 1 + 2 * n],
        p[1 + 2 * n : 1 + 3 * n],
        p[1 + 3 * n :],
    )
    e = r - y
    e_last = ca.if_else(started > 0.5, e_prev, e)
    out = ca.fmin(ca.fmax(kp * e + ki * integral + kd * (e - e_last) / dt, -u_max), u_max)
    xi_next = ca.vertcat(integral + dt * e, e, 1.0)
    function = ca.Function("pid_step", [u, xi, p], [ca.vertcat(out, e), xi_next])
    return StepFunction(
        name="pid" if n == 6 else f"pid{n}",
        description=f"discrete PID on {n} channels (eq. 5.48 form)",
        function=function,
        inputs=(Port("r", n, "", "reference"), Port("y", n, "", "measurement")),
        outputs=(Port("u", n, "", "control output"), Port("e", n, "", "error r - y")),
        parameters=parameters,
        initial_state=(0.0,) * (2 * n + 1),
    )
