"""The Coulomb friction as Exudyn's symbolic user function is the law -Fc tanh(qd / eps):
the same motion, bit for bit, as a Python force function with the C library's tanh."""

from __future__ import annotations

import math

import exudyn as exu
import numpy as np

from afp_cell.m20ia import M20iAParameters
from plant_exudyn.lockstep import LockstepConfig, LockstepSolver
from plant_exudyn.serial_robot import build_serial_robot


def _run(friction: str, steps: int = 400) -> np.ndarray:
    """Joint states under torques that reverse the joints; friction 'symbolic' (the plant's),
    'python' (a Python force function) or 'none' (the Coulomb term removed)."""
    params = M20iAParameters()
    fc, eps = np.asarray(params.coulomb, float), float(params.coulomb_eps)
    assert np.any(fc != 0.0)
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    model = build_serial_robot(mbs, params, np.zeros(6), np.zeros(6))
    if friction == "python":

        def force(mbs_, t, item, q, q_t):  # noqa: ARG001 - Exudyn's signature
            return [-fc[i] * math.tanh(q_t[i] / eps) for i in range(6)]

        mbs.SetObjectParameter(model.tree, "forceUserFunction", force)
    elif friction == "none":
        mbs.SetObjectParameter(model.tree, "forceUserFunction", 0)
    mbs.Assemble()
    stepper = LockstepSolver(mbs, LockstepConfig("RK44", end_of_step_accelerations=False))
    stepper.initialize(0.0)
    rng = np.random.default_rng(5)
    scale = np.array([20, 20, 8, 1, 0.5, 0.1])
    states = []
    for k in range(steps):
        tau = 40.0 * np.sin(0.03 * k + np.arange(6)) * scale + rng.normal(size=6)
        mbs.SetObjectParameter(model.tree, "jointForceVector", list(tau))
        stepper.advance((k + 1) * 1e-3, 1, 1e-3)
        states.append(np.concatenate([model.q(), model.qd()]))
    stepper.finalize()
    return np.array(states)


def test_symbolic_friction_is_the_python_law_bit_for_bit():
    symbolic, python = _run("symbolic"), _run("python")
    assert (np.diff(np.sign(symbolic[:, 6:]), axis=0) != 0).sum() >= 6  # the joints reverse
    assert np.array_equal(symbolic, python)
    # and the friction acts: without it the same torques give another motion
    assert np.abs(_run("none")[:, 6:] - symbolic[:, 6:]).max() > 1e-3
