"""Chapter 5's common-mode error: the slow error every controller shares in pbvs_case1/2 is the
thesis' law answering the 0.8 x nominal model's deficit, not the sensor chain (README, chapter 5).

Per axis, with the true model M X_dd + C X_d + G + tau_f = F and the law of eqs. 5.5-5.10
(F = k tau_c + Kp s + Ki int(s) + Kr sat(s / eps), k = nominal_scale), with X_dd = X_r_dd - s_dot:

    M s_dot + (Kp + Kr / eps) s + Ki int(s) = dU,   e_dot + gamma e = s        (eq. 5.29)

with dU = (1 - k) (M X_dd + C X_d + G + tau_f) the lumped uncertainty the plant outputs as
dU_true (eq. 6.3). The integral absorbs dU, but only as fast as dU changes: s ~ dU_dot / Ki,
e ~ dU_dot / (Ki gamma). dU depends on the pose (mostly the 0.2 G(X) the nominal model misses),
so dU_dot ~ (d dU / dX) X_d: an error proportional to the velocity, e ~ tau v_ref with
tau = (d dU / dX) / (Ki gamma). Integrating the per-axis linear model above (M = m_n / k, the
gains from the controller's parameters) with the recorded dU_true reproduces the slow error of
the full PBVS run (29 Hz camera, AKF, hold, transformer), and with k = 1 the lag is gone.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from controllers import task_smc
from controllers.parallel_dynamics import ParallelDynamics
from cosim.recording import read_csv
from cosim.run import run_plan
from cosim.scenario.apply import plan_scenario
from cosim.time import parse_duration

SCENARIOS = Path(__file__).parent.parent / "scenarios"
WINDOW = (8.0, 18.9)  # s: after the start transient, inside the run less the mean's span
MEAN = 58  # samples: a 2 s moving mean at 29 Hz takes out the controller-specific ripple


def run_case1(folder: Path, scale: float):
    """pbvs_case1's plain SMC for 20 s with nominal model `scale` x the true one."""
    path = folder / f"case1_k{scale:g}.yaml"
    path.write_text(
        f"extends: {(SCENARIOS / 'pbvs_case1.yaml').resolve()}\n"
        f"name: case1_k{scale:g}\n"
        "compare: null\n"
        "metrics: {control_effort: null}\n"
        "units:\n"
        f"  robot: {{parameters: {{nominal_scale: {scale}}}}}\n"
        f"  ctrl: {{controller: task_smc, parameters: {{nominal_scale: {scale}}}}}\n"
        "record:\n"
        "  signals: [reference.y, reference.y_dot, robot.pose, robot.dU_true]\n"
    )
    plan = plan_scenario(path, [SCENARIOS])
    result = run_plan(plan, folder / path.stem, False, parse_duration("20 s"))
    ctrl = plan.system.units["ctrl"].unit.step
    par = {p.name: np.asarray(p.start, float) for p in ctrl.parameters}
    return read_csv(result.csv), par


def moving_mean(x: np.ndarray) -> np.ndarray:
    k = np.ones(MEAN) / MEAN
    return np.apply_along_axis(lambda c: np.convolve(c, k, mode="same"), 0, x)


def closed_form(t, du, m, k_lin, ki, gamma, sub=20):
    """e of M s_dot = -k_lin s - Ki I + dU, I_dot = s, e_dot = s - gamma e from rest (RK4,
    dU linear between the samples)."""

    def f(z, d):
        s, i, e = z
        return np.array([(d - k_lin * s - ki * i) / m, s, s - gamma * e])

    z, out = np.zeros(3), [0.0]
    for k in range(len(t) - 1):
        h = (t[k + 1] - t[k]) / sub
        for j in range(sub):
            d0, dm, d1 = (du[k] + (du[k + 1] - du[k]) * (j + a) / sub for a in (0.0, 0.5, 1.0))
            k1 = f(z, d0)
            k2 = f(z + h / 2 * k1, dm)
            k3 = f(z + h / 2 * k2, dm)
            k4 = f(z + h * k3, d1)
            z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(z[2])
    return np.asarray(out)


def lag(e: np.ndarray, v: np.ndarray) -> float:
    """tau of the least-squares fit e = tau v + b."""
    return float(np.linalg.lstsq(np.column_stack([v, np.ones_like(v)]), e, rcond=None)[0][0])


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("lag")
    return {scale: run_case1(folder, scale) for scale in (0.8, 1.0)}


def test_the_slow_error_is_the_laws_answer_to_the_model_deficit(runs):
    rec, par = runs[0.8]
    t = rec.time
    m_true = task_smc.nominal_inertia(ParallelDynamics(), 0.8) / 0.8
    du = rec.signal("robot.dU_true")
    slow = moving_mean(rec.signal("reference.y") - rec.signal("robot.pose"))
    v = rec.signal("reference.y_dot")
    inside = (t >= WINDOW[0]) & (t <= WINDOW[1])
    for ax in range(6):
        k_lin = par["Kp"][ax] + par["Kr"][ax] / par["eps"][ax]
        pred = closed_form(t, du[:, ax] - du[0, ax], m_true[ax], k_lin, par["Ki"][ax],
                           par["gamma"][ax])  # fmt: skip
        pred = moving_mean(pred[:, None])[:, 0]
        meas, model = slow[inside, ax], pred[inside]
        r2 = 1.0 - np.sum((meas - model) ** 2) / np.sum((meas - meas.mean()) ** 2)
        tau_meas, tau_model = lag(meas, v[inside, ax]), lag(model, v[inside, ax])
        assert r2 > 0.8, (ax, r2)
        assert abs(tau_meas - tau_model) < 0.2 * abs(tau_model), (ax, tau_meas, tau_model)
    # the lag is the one the README names: ~0.1 s on x, the robot behind the reference
    assert 0.05 < lag(slow[inside, 0], v[inside, 0]) < 0.3


def test_an_exact_nominal_model_removes_the_lag(runs):
    taus = {}
    for scale, (rec, _) in runs.items():
        t = rec.time
        inside = (t >= WINDOW[0]) & (t <= WINDOW[1])
        slow = moving_mean(rec.signal("reference.y") - rec.signal("robot.pose"))[inside]
        v = rec.signal("reference.y_dot")[inside]
        taus[scale] = np.array([lag(slow[:, ax], v[:, ax]) for ax in range(6)])
    assert np.all(np.abs(taus[1.0]) < 0.15 * np.abs(taus[0.8])), taus
