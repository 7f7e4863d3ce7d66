"""Discrete PID on a vector of channels (the form of eq. 5.48, per channel).

    e_k = r_k - y_k
    u_k = kp e_k + ki I_k + kd (e_k - e_{k-1}) / dt,   clipped to +-u_max
    I_{k+1} = I_k + dt e_k                            (forward Euler, as the SMC's integral)

The derivative acts on the error, as eq. 5.48 writes it; at the first sample e_{-1} = e_0 (no
derivative kick). A general joint/axis controller, and the cheapest controller FMU of the
registry (used by the master-versus-libcosim benchmark).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

import casadi as ca

from controllers.build_options import build_options
from controllers.layout import Field, Layout
from controllers.spec import StepFunction
from cosim.kind import Bound, option


def layouts(n: int) -> tuple[Layout, Layout, Layout, Layout]:
    """Inputs, outputs, parameters and state of an n-channel PID."""
    inputs = Layout("pid input", (Field("r", n, "", "reference"), Field("y", n, "", "measurement")))
    outputs = Layout(
        "pid output", (Field("u", n, "", "control output"), Field("e", n, "", "error r - y"))
    )
    parameters = Layout(
        "pid parameter",
        (
            Field("dt", 1, "s", "sample period", 0.001),
            Field("kp", n, "", "proportional gain", 1.0),
            Field("ki", n, "1/s", "integral gain", 0.0),
            Field("kd", n, "s", "derivative gain", 0.0),
            Field("u_max", n, "", "output saturation", 1e9),
        ),
    )
    state = Layout(
        "pid state",
        (
            Field("integral", n, "", "integral of e up to t_k"),
            Field("e_prev", n, "", "error of the previous sample"),
            Field("started", 1, "", "1 after the first sample"),
        ),
    )
    return inputs, outputs, parameters, state


def make_pid(size: int = 6, **overrides: object) -> StepFunction:
    """A `size`-channel PID; overrides replace parameter defaults (kp, ki, kd, u_max, dt)."""
    n = int(size)
    inputs, outputs, parameters, state = layouts(n)
    values = parameters.resolve(overrides)
    u, xi, p = inputs.symbol("u"), state.symbol("xi"), parameters.symbol("p")
    inp, st, par = inputs.split(u), state.split(xi), parameters.split(p)
    e = inp["r"] - inp["y"]
    e_last = ca.if_else(st["started"] > 0.5, st["e_prev"], e)
    law = par["kp"] * e + par["ki"] * st["integral"] + par["kd"] * (e - e_last) / par["dt"]
    out = ca.fmin(ca.fmax(law, -par["u_max"]), par["u_max"])
    xi_next = state.compose(integral=st["integral"] + par["dt"] * e, e_prev=e, started=1.0)
    function = ca.Function("pid_step", [u, xi, p], [outputs.compose(u=out, e=e), xi_next])
    return StepFunction.from_layouts(
        "pid" if n == 6 else f"pid{n}",
        f"discrete PID on {n} channels (eq. 5.48 form)",
        function,
        inputs=inputs,
        outputs=outputs,
        parameters=parameters,
        state=state,
        values=values,
    )


@dataclass(frozen=True)
class PidOptions:
    """The PID's channel count; its parameter defaults follow it (sizes checked at build)."""

    size: Annotated[int, Bound(ge=1)] = option(None, "channels (default 6)")


BUILD_OPTIONS = build_options("pid", layouts(1)[2], PidOptions, sized=False)
