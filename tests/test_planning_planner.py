"""The time-jerk optimal planner (eqs. 4.2-4.20): closed form, dense limits, warm starts.

The thesis' digits (3.5218 s, 6.2128 s) depend on its unpublished R, so the exact test is the
closed form: with no active constraint the optimum of eq. 4.2 is the rest-to-rest quintic at
t_f = (5 (1 - lambda) 720 sum R_i dq_i^2 / lambda)^(1/6).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from planning import quintic
from planning.check import dense_check
from planning.errors import PlanningError
from planning.joint_planner import JointPlanner, near_minimum_time
from planning.limits import QUANTITIES, JointLimits
from planning.trajectory import Segment, Trajectory

Q0_SIM = np.zeros(6)
QF_SIM = np.array([np.pi / 6, np.pi / 6, -np.pi / 3, -np.pi / 6, np.pi / 4, np.pi / 6])
Q0_EXP = np.radians([-55, 55, -40, -0.7, 95, -13])
QF_EXP = np.radians([-45, 35, -50, -0.7, 95, -13])


@pytest.fixture(scope="module")
def planner():
    return JointPlanner(knots=10)


@pytest.mark.parametrize(
    "q0, qf, lam, r",
    [
        (Q0_SIM, QF_SIM, 0.3, None),
        (Q0_EXP, QF_EXP, 0.08, None),
        (Q0_SIM, QF_SIM, 0.5, np.array([4.0, 2.0, 1.0, 0.5, 0.5, 0.25])),
    ],
)
def test_unconstrained_optimum_is_the_closed_form_quintic(planner, q0, qf, lam, r):
    res = planner.plan(q0, qf, lam, r=r)
    t_closed = quintic.optimal_time(q0, qf, lam, r)
    assert res.t_f == pytest.approx(t_closed, rel=1e-4)
    assert res.rounds == 1 and res.check.holds()
    s = res.check.samples
    q, qd, qdd = quintic.profile(q0, qf, t_closed, s.t)
    np.testing.assert_allclose(s.q, q, atol=1e-5)
    np.testing.assert_allclose(s.qd, qd, atol=1e-5)


def test_dense_check_samples_between_knots_and_sees_an_overshoot():
    """A quintic that is too fast: the check's peak velocity is the closed-form 1.875 dq / T,
    which falls between the 10 knots, and the torque rate equals finite differences."""
    t_f, n = 0.5, 10
    limits = JointLimits.from_robot()
    times = Segment(0.0, t_f, np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, 6))).knot_times()
    traj = Trajectory((Segment(0.0, t_f, *quintic.profile(Q0_SIM, QF_SIM, t_f, times)),))
    planner = JointPlanner(knots=n)
    check = dense_check(traj, planner.model, limits)
    assert check.n_points >= 1000
    assert len(np.setdiff1d(check.samples.t, times)) >= 2000
    expected = quintic.PEAK_VELOCITY * np.abs(QF_SIM) / t_f / limits.array("qd_max")
    np.testing.assert_allclose(check.ratios["velocity"], expected, rtol=1e-5)
    assert not check.holds() and check.worst()[0] in QUANTITIES
    # chain-rule torque rate against central differences of the dense torques
    s = check.samples
    fd = np.gradient(check.torques, s.t, axis=0)
    inner = slice(5, -5)
    np.testing.assert_allclose(check.torque_rates[inner], fd[inner], rtol=2e-2, atol=1.0)


def test_fast_plan_holds_every_limit_densely_where_the_knots_alone_do_not():
    """lambda -> 1 with one polynomial of 10 knots: the plan held only at the knots overshoots
    between them; the dense back-off returns one that holds at every one of >= 1000 samples."""
    planner = JointPlanner(knots=10)
    r = 1.0 / planner.limits.array("jerk_max") ** 2
    knots_only = planner.plan(Q0_SIM, QF_SIM, 0.95, r=r, enforce_dense=False)
    assert not knots_only.check.holds()
    held = planner.plan(Q0_SIM, QF_SIM, 0.95, r=r)
    assert held.rounds > 1 and held.check.holds() and held.check.n_points >= 1000
    assert held.t_f >= knots_only.t_f
    for name in QUANTITIES:
        assert np.all(held.check.ratios[name] <= 1.0 + 1e-6), name
    assert held.check.position_violation == 0.0


def test_warm_start_primal_and_dual_cuts_iterations_on_a_replan(planner):
    first = planner.plan(Q0_SIM, QF_SIM, 0.3)
    goal = QF_SIM + np.radians([2.0, -1.0, 1.5, 0.0, -2.0, 1.0])
    cold = planner.plan(Q0_SIM, goal, 0.3)
    warm = planner.plan(Q0_SIM, goal, 0.3, warm=first)
    assert warm.t_f == pytest.approx(cold.t_f, rel=1e-7)
    assert warm.iterations < cold.iterations


def test_near_minimum_time_holds_every_limit_and_beats_the_scaled_quintic():
    res = near_minimum_time(Q0_SIM, QF_SIM)
    assert res.check.holds() and res.check.n_points >= 1000
    # the simplest time-scaled plan: the quintic stretched until it holds every limit densely
    planner = JointPlanner(knots=10)
    t_quintic = quintic.feasible_time(Q0_SIM, QF_SIM, planner.limits)
    n = 10
    while True:
        times = Segment(0.0, t_quintic, *(3 * [np.zeros((n, 6))])).knot_times()
        seg = Segment(0.0, t_quintic, *quintic.profile(Q0_SIM, QF_SIM, t_quintic, times))
        if dense_check(Trajectory((seg,)), planner.model, planner.limits).holds():
            break
        t_quintic *= 1.02
    assert res.t_f < 0.9 * t_quintic
    worst = max(float(v.max()) for v in res.check.ratios.values())
    assert worst > 0.99  # a minimum-time plan rides some limit


def test_bad_input_says_what_is_wrong(planner):
    with pytest.raises(PlanningError, match=r"lambda must lie in \(0, 1\)"):
        planner.plan(Q0_SIM, QF_SIM, 1.0)
    with pytest.raises(PlanningError, match=r"lambda must lie in \(0, 1\)"):
        planner.plan(Q0_SIM, QF_SIM, 0.0)
    bad = QF_SIM.copy()
    bad[4] = np.radians(150.0)
    with pytest.raises(PlanningError, match=r"qf: joint 5 = 2.6180 rad \(150.0 deg\) is outside"):
        planner.plan(Q0_SIM, bad, 0.3)
    with pytest.raises(PlanningError, match="q0 must be 6"):
        planner.plan(np.zeros(5), QF_SIM, 0.3)
    with pytest.raises(PlanningError, match="tau_max of joint 3 must be > 0"):
        replace(JointLimits.from_robot(), tau_max=(1.0, 1.0, 0.0, 1.0, 1.0, 1.0))


def test_infeasible_limits_name_the_binding_constraint():
    weak = replace(JointLimits.from_robot(), tau_max=(1200.0, 100.0, 600.0, 90.0, 90.0, 45.0))
    with pytest.raises(PlanningError, match=r"torque limit of joint 2 \(100 N m\) is below the st"):
        JointPlanner(weak, knots=10).plan(Q0_EXP, QF_EXP, 0.3)
    # holdable at both ends, not on the way: the arm must pass through horizontal
    qa, qb = np.array([0, -0.2, 0, 0, 0, 0.0]), np.array([0, 2.7, 0, 0, 0, 0.0])
    weak = replace(JointLimits.from_robot(), tau_max=(1200.0, 230.0, 600.0, 90.0, 90.0, 45.0))
    with pytest.raises(PlanningError, match="infeasible.*the torque limit of joint 2 binds"):
        JointPlanner(weak, knots=10).plan(qa, qb, 0.3)
