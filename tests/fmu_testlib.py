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


# A minimal FMI host in C (compiled by the tests with -DFMI=2 or -DFMI=3): loads the binary
# with dlopen, instantiates, sets kp (value reference 5 of the test controller), runs N
# steps of h = dt with e = (0.01 (k + 1), -0.02 k) on value references 0, 1 and prints the
# outputs tau (value references 2, 3) with %.17g, which round-trips float64 exactly.
# usage: host LIBRARY GUID N DT KP
C_HOST = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#if FMI == 2
#include "fmi2Functions.h"
#else
#include "fmi3Functions.h"
#endif

static void *sym(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) { fprintf(stderr, "missing symbol %s\n", name); exit(2); }
    return f;
}
#define LOAD(name) name##TYPE *name = (name##TYPE *)sym(lib, #name)
#define CHECK(call) do { int s_ = (call); if (s_ > 1) { \
    fprintf(stderr, "%s returned %d\n", #call, s_); return 1; } } while (0)

#if FMI == 2
static void logger(fmi2ComponentEnvironment e, fmi2String i, fmi2Status s, fmi2String c,
                   fmi2String m, ...) { (void)e; (void)i; fprintf(stderr, "%d %s %s\n", s, c, m); }
#else
static void logger(fmi3InstanceEnvironment e, fmi3Status s, fmi3String c, fmi3String m) {
    (void)e; fprintf(stderr, "%d %s %s\n", s, c, m); }
#endif

int main(int argc, char **argv) {
    if (argc != 6) { fprintf(stderr, "usage: host LIBRARY GUID N DT KP\n"); return 2; }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    int n = atoi(argv[3]);
    double dt = strtod(argv[4], NULL), kp = strtod(argv[5], NULL);
    const unsigned int vr_e[2] = {0, 1}, vr_tau[2] = {2, 3}, vr_kp[1] = {5};
    double e[2], tau[2];
#if FMI == 2
    LOAD(fmi2Instantiate); LOAD(fmi2SetupExperiment); LOAD(fmi2EnterInitializationMode);
    LOAD(fmi2ExitInitializationMode); LOAD(fmi2SetReal); LOAD(fmi2GetReal); LOAD(fmi2DoStep);
    LOAD(fmi2Terminate); LOAD(fmi2FreeInstance);
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("host", fmi2CoSimulation, argv[2], "", &cb, 0, 0);
    if (!c) { fprintf(stderr, "instantiate failed\n"); return 1; }
    CHECK(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0));
    CHECK(fmi2SetReal(c, vr_kp, 1, &kp));
    CHECK(fmi2EnterInitializationMode(c));
    CHECK(fmi2ExitInitializationMode(c));
    for (int k = 0; k < n; ++k) {
        e[0] = 0.01 * (double)(k + 1); e[1] = -0.02 * (double)k;
        CHECK(fmi2SetReal(c, vr_e, 2, e));
        CHECK(fmi2DoStep(c, (double)k * dt, dt, 1));
        CHECK(fmi2GetReal(c, vr_tau, 2, tau));
        printf("%.17g %.17g\n", tau[0], tau[1]);
    }
    CHECK(fmi2Terminate(c));
    fmi2FreeInstance(c);
#else
    LOAD(fmi3InstantiateCoSimulation); LOAD(fmi3EnterInitializationMode);
    LOAD(fmi3ExitInitializationMode); LOAD(fmi3SetFloat64); LOAD(fmi3GetFloat64);
    LOAD(fmi3DoStep); LOAD(fmi3Terminate); LOAD(fmi3FreeInstance);
    fmi3Instance c = fmi3InstantiateCoSimulation("host", argv[2], "", fmi3False, fmi3False,
                                                 fmi3False, fmi3False, NULL, 0, NULL, logger,
                                                 NULL);
    if (!c) { fprintf(stderr, "instantiate failed\n"); return 1; }
    CHECK(fmi3SetFloat64(c, vr_kp, 1, &kp, 1));
    CHECK(fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0));
    CHECK(fmi3ExitInitializationMode(c));
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
    for (int k = 0; k < n; ++k) {
        e[0] = 0.01 * (double)(k + 1); e[1] = -0.02 * (double)k;
        CHECK(fmi3SetFloat64(c, vr_e, 2, e, 2));
        CHECK(fmi3DoStep(c, (double)k * dt, dt, fmi3True, &event, &terminate, &early, &last));
        CHECK(fmi3GetFloat64(c, vr_tau, 2, tau, 2));
        printf("%.17g %.17g\n", tau[0], tau[1]);
    }
    CHECK(fmi3Terminate(c));
    fmi3FreeInstance(c);
#endif
    return 0;
}
"""


def host_inputs(k: int) -> np.ndarray:
    """The input sequence of C_HOST, computed with the same float64 operations."""
    return np.array([0.01 * float(k + 1), -0.02 * float(k)])


def closed_loop(step: StepFunction, fmu_path, n: int) -> np.ndarray:
    """n closed-loop steps of the FMU through FmuUnit with h == dt; outputs, shape (n, n_y)."""
    from controllers.spec import unpack
    from cosim.units.fmu import FmuUnit

    dt = float(step.default_parameters()[0])
    dt_ns = round(dt * 1e9)
    plant = FeedbackPlant(step, dt)
    unit = FmuUnit("ctrl", fmu_path, feedthrough=True)
    ys = np.zeros((n, step.n_y))
    try:
        unit.setup({}, 0)
        unit.start()
        for k in range(n):
            unit.set_inputs(unpack(step.inputs, plant.inputs(k)))
            unit.do_step(k * dt_ns, dt_ns)
            out = unit.get_outputs()
            ys[k] = np.concatenate([out[p.name] for p in step.outputs])
            plant.advance(ys[k])
    finally:
        unit.end()
    return ys
