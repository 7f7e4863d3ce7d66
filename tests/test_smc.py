"""Closed loop: SMC step function (CasADi) + Exudyn M-20iA plant at 1 ms, no master.

q_d = A sin(0.5 t) (thesis 6.6.1: sinusoid at 0.5 rad/s; amplitudes A chosen well inside the
joint limits), q(0) = 0, nominal model 0.8 x plant, disturbance of the thesis
tau_d = [2 sin t, 2 sin t, 2 sin t, 2 cos t, 2 cos t, 2 cos t].
"""

from __future__ import annotations

import numpy as np
import pytest

from afp_cell.m20ia import M20iAParameters
from controllers.layout import LayoutError
from controllers.serial_dynamics import SerialDynamics
from controllers.smc import error_bound, make_serial_smc
from controllers.spec import unpack
from plant_exudyn.serial_robot import SerialRobotUnit

AMPLITUDE = np.array([0.5, 0.3, 0.3, 0.8, 0.6, 0.8])  # rad
DT_NS = 1_000_000
T_END = 3.0
T_TRANSIENT = 1.0


def _desired(t):
    w = 0.5
    return (
        AMPLITUDE * np.sin(w * t),
        w * AMPLITUDE * np.cos(w * t),
        -(w**2) * AMPLITUDE * np.sin(w * t),
    )


def _disturbance(t):
    return np.array([2 * np.sin(t)] * 3 + [2 * np.cos(t)] * 3)


def _closed_loop(disturbed: bool, **overrides):
    smc = make_serial_smc(**overrides)
    p = smc.default_parameters()
    robot = SerialRobotUnit("robot")
    robot.setup({}, 0)
    robot.start()
    xi = np.array(smc.initial_state)
    out = robot.get_outputs()
    errors = []
    for k in range(int(round(T_END / 1e-3))):
        t = k * 1e-3
        u = np.concatenate([*_desired(t), out["q"], out["qd"]])
        y, xi = smc.evaluate(u, xi, p)
        tau_d = _disturbance(t) if disturbed else np.zeros(6)
        robot.set_inputs({"tau": unpack(smc.outputs, y)["tau"], "tau_d": tau_d})
        robot.do_step(k * DT_NS, DT_NS)
        out = robot.get_outputs()
        errors.append(unpack(smc.outputs, y)["e"])
    return np.array(errors), unpack(smc.parameters, p)


def _lumped_uncertainty_bound(disturbed: bool) -> np.ndarray:
    """D_j = sup |dU_j| along the reference, dU = 0.2 (M qdd + C qd + G + tau_f) + tau_d."""
    dyn = SerialDynamics(M20iAParameters())
    t = np.linspace(0.0, T_END, 301)
    d = np.zeros(6)
    for tk in t:
        q, qd, qdd = _desired(tk)
        full = np.array(dyn.inverse_dynamics(q, qd, qdd)).ravel()
        full += np.array(dyn.friction(qd)).ravel()
        d = np.maximum(d, 0.2 * np.abs(full))
    return d + (2.0 if disturbed else 0.0)


@pytest.fixture(scope="module")
def runs():
    return {flag: _closed_loop(flag) for flag in (True, False)}


def test_amplitudes_inside_joint_limits():
    p = M20iAParameters()
    assert np.all(AMPLITUDE < np.minimum(-np.array(p.q_min), np.array(p.q_max)))


def test_tracking_error_below_derived_bound_with_disturbance(runs):
    errors, par = runs[True]
    window = errors[int(T_TRANSIENT / 1e-3) :]
    bound = error_bound(par["Ks"], par["zeta"], _lumped_uncertainty_bound(True))
    worst = np.max(np.abs(window), axis=0)
    assert np.all(np.isfinite(errors))
    assert np.all(worst < bound), (worst, bound)


def test_disturbance_makes_errors_larger(runs):
    window = slice(int(T_TRANSIENT / 1e-3), None)
    rms_d = np.sqrt(np.mean(runs[True][0][window] ** 2, axis=0))
    rms_0 = np.sqrt(np.mean(runs[False][0][window] ** 2, axis=0))
    # The disturbance acts on every joint; on the light wrist it dominates.
    assert np.sum(rms_0) < np.sum(rms_d)
    assert np.all(rms_0[3:] < rms_d[3:])


def test_boundary_layer_variant_is_stable_and_tracks():
    errors, par = _closed_loop(True, switching=1.0)
    window = errors[int(T_TRANSIENT / 1e-3) :]
    bound = error_bound(par["Ks"], par["zeta"], _lumped_uncertainty_bound(True))
    assert np.all(np.max(np.abs(window), axis=0) < bound)


def test_step_function_layout():
    smc = make_serial_smc()
    assert [p.name for p in smc.inputs] == ["q_d", "qd_d", "qdd_d", "q", "qd"]
    assert [p.name for p in smc.outputs] == ["tau", "s", "e"]
    assert smc.parameters[0].name == "dt" and smc.n_x == 6
    assert [p.name for p in smc.state] == ["integral"]
    with pytest.raises(LayoutError, match=r"unknown smc parameter\(s\) \['gain'\]"):
        make_serial_smc(gain=1.0)
    with pytest.raises(LayoutError, match="smc parameter 'Ks' needs 1 or 6 values, got 2"):
        make_serial_smc(Ks=[1.0, 2.0])
