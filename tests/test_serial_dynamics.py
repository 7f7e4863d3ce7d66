"""The CasADi nominal model (RNEA) against the Exudyn kinematic tree, and its properties."""

from __future__ import annotations

import casadi as ca
import exudyn as exu
import numpy as np
import pytest

from afp_cell.m20ia import M20iAParameters
from controllers.serial_dynamics import SerialDynamics
from plant_exudyn.serial_robot import build_serial_robot

# A tilted, shifted base exercises the base-rotation folding of the plant builder.
PARAMS = M20iAParameters(base_pose=(0.4, -0.3, 0.2, 0.5, 0.15, -0.1))


@pytest.fixture(scope="module")
def models():
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    robot = build_serial_robot(mbs, PARAMS)
    mbs.Assemble()
    return sc, robot, SerialDynamics(PARAMS)


def _exudyn_terms(robot, q, qd):
    """M, C qd + tau_f, G of the plant: ODE2LHS = C qd + G + tau_f - tau (tau = 0 here)."""
    mbs, sd = robot.mbs, robot.mbs.systemData
    sd.SetODE2Coordinates(list(q))
    sd.SetODE2Coordinates_t([0.0] * 6)
    m = mbs.ComputeItem(robot.tree, exu.ComputeItemType.MassMatrix)
    g = np.array(mbs.ComputeItem(robot.tree, exu.ComputeItemType.ODE2LHS))
    sd.SetODE2Coordinates_t(list(qd))
    lhs = np.array(mbs.ComputeItem(robot.tree, exu.ComputeItemType.ODE2LHS))
    return np.array(m), lhs - g, g


def _rel(a, b):
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


def test_casadi_model_equals_exudyn_plant_at_random_configurations(models):
    _, robot, dyn = models
    rng = np.random.default_rng(7)
    lo, hi = np.array(PARAMS.q_min), np.array(PARAMS.q_max)
    for _ in range(20):
        q = rng.uniform(lo, hi)
        qd = rng.uniform(-1.0, 1.0, 6) * np.array(PARAMS.qd_max)
        m, c_qd_f, g = _exudyn_terms(robot, q, qd)
        assert _rel(np.array(dyn.M(q)), m) < 1e-9
        assert _rel(np.array(dyn.G(q)).ravel(), g) < 1e-9
        ours = np.array(dyn.C(q, qd)) @ qd + np.array(dyn.friction(qd)).ravel()
        assert _rel(ours, c_qd_f) < 1e-9
        # flange pose: CasADi forward kinematics against the plant's sensors
        assert np.max(np.abs(np.array(dyn.flange_transform(q)) - robot.flange_transform())) < 1e-12


def test_mass_matrix_symmetric_positive_definite(models):
    _, _, dyn = models
    rng = np.random.default_rng(3)
    for _ in range(20):
        m = np.array(dyn.M(rng.uniform(-2.5, 2.5, 6)))
        assert np.max(np.abs(m - m.T)) < 1e-12 * np.max(np.abs(m))
        assert np.min(np.linalg.eigvalsh(m)) > 0.0


def test_property_2_mdot_minus_2c_is_skew_symmetric(models):
    """Mdot from central differences of M along qd (independent of the AD used to build C)."""
    _, _, dyn = models
    rng = np.random.default_rng(11)
    h = 1e-6
    for _ in range(10):
        q, qd = rng.uniform(-2.0, 2.0, 6), rng.uniform(-2.0, 2.0, 6)
        m_dot = (np.array(dyn.M(q + h * qd)) - np.array(dyn.M(q - h * qd))) / (2.0 * h)
        n = m_dot - 2.0 * np.array(dyn.C(q, qd))
        scale = np.max(np.abs(m_dot)) + np.max(np.abs(n))
        assert np.max(np.abs(n + n.T)) < 1e-6 * scale
        x = rng.normal(size=6)
        assert abs(x @ n @ x) < 1e-6 * scale * (x @ x)


def test_reach_is_1811_mm():
    """Data sheet reach: J1 axis to wrist centre (J5 axis), arm stretched horizontally."""
    dyn = SerialDynamics(M20iAParameters())
    q = ca.SX.sym("q", 6)
    t = dyn.forward_kinematics(q)
    wrist = t[:3, 3] - 0.100 * t[:3, 2]  # F_es z is the J6 axis; J5 sits 0.100 m behind
    wrist_fn = ca.Function("wrist", [q], [wrist])
    p = M20iAParameters()
    q3 = np.linspace(p.q_min[2], p.q_max[2], 20001)
    qs = np.zeros((6, q3.size))
    qs[2] = q3
    w = np.array(wrist_fn.map(q3.size)(qs))
    j2 = np.array([0.150, 0.0, 0.525])
    d = np.linalg.norm(w - j2[:, None], axis=0)
    k = int(np.argmax(d))
    # turn J2 so that this wrist centre lies at J2's height (within the J2 limits)
    v = w[:, k] - j2
    q2 = np.arctan2(v[2], v[0])  # rotation about +y that takes v into the horizontal
    assert p.q_min[1] <= q2 <= p.q_max[1]
    best = qs[:, k].copy()
    best[1] = q2
    wk = np.array(wrist_fn(best)).ravel()
    assert abs(wk[2] - 0.525) < 1e-9
    assert np.hypot(wk[0], wk[1]) == pytest.approx(1.811, abs=1e-3)
