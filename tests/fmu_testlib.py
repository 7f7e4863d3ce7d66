"""Helpers for the FMU tests: a small test controller, the step functions to cover, a plant.

The test controller is a discrete PI law on a 2-vector error with a leaky integrator
(the leak uses exp, so the glibc symbol pinning is exercised) and a tanh output limit:

    xi_next = exp(-dt / t_leak) * xi + dt * e
    tau     = tau_max * tanh((kp * e + ki * xi_next) / tau_max)
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import numpy as np

from controllers.spec import StepFunction
from cosim.unit import Port


def make_test_pi(kp: float = 8.0, ki: float = 20.0, dt: float = 1e-3) -> StepFunction:
    """The 2-axis leaky PI controller of the module docstring."""
    e = ca.SX.sym("e", 2)
    xi = ca.SX.sym("xi", 2)
    p = ca.SX.sym("p", 5)
    dt_, kp_, ki_, tau_max, t_leak = (p[i] for i in range(5))
    xi_next = ca.exp(-dt_ / t_leak) * xi + dt_ * e
    tau = tau_max * ca.tanh((kp_ * e + ki_ * xi_next) / tau_max)
    return StepFunction(
        name="test_pi",
        description="2-axis leaky PI controller (test model)",
        function=ca.Function("test_pi_step", [e, xi, p], [tau, xi_next]),
        inputs=(Port("e", 2, "rad", "tracking error"),),
        outputs=(Port("tau", 2, "N.m", "torque command", (0.0,)),),
        parameters=(
            Port("dt", 1, "s", "sample period", (dt,)),
            Port("kp", 1, "", "proportional gain", (kp,)),
            Port("ki", 1, "", "integral gain", (ki,)),
            Port("tau_max", 1, "N.m", "torque limit", (50.0,)),
            Port("t_leak", 1, "s", "integrator leak time constant", (2.0,)),
        ),
        initial_state=(0.0, 0.0),
    )


def step_functions() -> dict[str, Callable[[], StepFunction]]:
    """The test controller plus every controller the registry can import."""
    out: dict[str, Callable[[], StepFunction]] = {"test_pi": make_test_pi}
    try:
        from controllers import registry
    except ImportError:
        return out
    for name, factory in registry.available().items():
        out[name] = factory
    return out


class FeedbackPlant:
    """A simple discrete plant that closes the loop around any step function.

    For the test controller (input `e`, output `tau`) it is a damped unit inertia per axis,
    integrated with semi-implicit Euler, tracking r = 0.5 sin(2 t); for any other controller
    the inputs are start values plus a slow sinusoid plus 0.05 tanh(B y) of the last outputs
    (B a fixed pseudo-random matrix), so outputs feed back into the next inputs.
    """

    def __init__(self, step: StepFunction, dt: float):
        self.step, self.dt = step, dt
        self.pi = step.name == "test_pi"
        self.q = np.zeros(2)
        self.qd = np.zeros(2)
        rng = np.random.default_rng(7)
        self.B = rng.standard_normal((step.n_u, step.n_y)) / max(1, step.n_y)
        self.u0 = np.concatenate([p.start_value() for p in step.inputs])
        self.y = np.zeros(step.n_y)

    def inputs(self, k: int) -> np.ndarray:
        t = k * self.dt
        if self.pi:
            return 0.5 * np.sin(2.0 * t) * np.ones(2) - self.q
        phase = np.arange(self.step.n_u)
        return self.u0 + 0.1 * np.sin(0.5 * t + phase) + 0.05 * np.tanh(self.B @ self.y)

    def advance(self, y: np.ndarray) -> None:
        self.y = np.asarray(y, float)
        if self.pi:
            self.qd = self.qd + self.dt * (self.y - 0.5 * self.qd)
            self.q = self.q + self.dt * self.qd


def reference_run(step: StepFunction, n: int, p: np.ndarray | None = None) -> np.ndarray:
    """n closed-loop steps with StepFunction.evaluate; returns the outputs, shape (n, n_y)."""
    p = step.default_parameters() if p is None else p
    plant = FeedbackPlant(step, float(p[0]))
    xi = np.asarray(step.initial_state, float)
    ys = np.zeros((n, step.n_y))
    for k in range(n):
        y, xi = step.evaluate(plant.inputs(k), xi, p)
        ys[k] = y
        plant.advance(y)
    return ys
