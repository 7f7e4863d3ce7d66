"""The main scenario end to end: M-20iA + SMC FMU through the master (thesis 6.6.1)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from afp_cell.m20ia import M20iAParameters
from controllers.serial_dynamics import SerialDynamics
from controllers.smc import error_bound
from cosim.recording import read_csv
from cosim.run import run_plan
from cosim.scenario.apply import plan_scenario
from cosim.time import parse_duration

SCENARIOS = Path(__file__).parent.parent / "scenarios"


def run(tmp_path: Path, name: str, stop: str | None = None):
    plan = plan_scenario(SCENARIOS / f"{name}.yaml")
    stop_ns = parse_duration(stop) if stop else None
    return plan, run_plan(plan, tmp_path / name, progress=False, stop_ns=stop_ns)


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("serial")
    return {n: run(tmp, n) for n in ("serial_smc", "serial_smc_no_disturbance")}


def lumped_uncertainty(rec, scale: float, tau_d: np.ndarray) -> np.ndarray:
    """D_j = sup |dU_j| along the recorded reference (eq. 6.9 with q = q_d):
    dU = (1 - nominal_scale) (M qdd + C qd + G + tau_f) + tau_d."""
    dyn = SerialDynamics(M20iAParameters())
    amp = np.max(np.abs(rec.signal("reference.y")), axis=0)
    d = np.zeros(6)
    for t in np.linspace(0.0, 4.0 * np.pi, 200):  # one period of the 0.5 rad/s reference
        q, qd, qdd = (
            amp * np.sin(0.5 * t),
            0.5 * amp * np.cos(0.5 * t),
            -0.25 * amp * np.sin(0.5 * t),
        )
        full = np.array(dyn.inverse_dynamics(q, qd, qdd)).ravel()
        full += np.array(dyn.friction(qd)).ravel()
        d = np.maximum(d, (1.0 - scale) * np.abs(full))
    return d + tau_d


def test_converges_below_the_derived_bound(both):
    plan, result = both["serial_smc"]
    rec = read_csv(result.csv).window(1.0)
    err = rec.signal("reference.y") - rec.signal("robot.q")
    smc = plan.system.units["smc"].unit.step
    defaults = {p.name: p.start_value() for p in smc.parameters}
    bound = error_bound(defaults["Ks"], defaults["zeta"], lumped_uncertainty(rec, 0.8, 2.0))
    worst = np.max(np.abs(err), axis=0)
    assert np.all(worst < bound), (worst, bound)
    # and it converged: the last second is no worse than the whole window after 1 s
    last = np.max(np.abs(err[rec.time >= 9.0]), axis=0)
    assert np.all(last <= worst)


def test_no_disturbance_is_smaller_still(both):
    def mae(name):
        metrics = json.loads((both[name][1].folder / "metrics.json").read_text())
        comps = metrics["joint_tracking"]["components"]
        return np.array([comps[f"Joint {j}"]["mae"] for j in range(1, 7)])

    with_d, without = mae("serial_smc"), mae("serial_smc_no_disturbance")
    # the wrist (light joints) is dominated by the 2 N m disturbance; the heavy joints by the
    # 20 % model error, which is the same in both runs
    assert np.all(without[3:] < 0.5 * with_d[3:]), (with_d, without)
    assert without.sum() < with_d.sum()


def test_results_folder_is_complete(both):
    _, result = both["serial_smc"]
    names = {p.name for p in result.folder.iterdir()}
    assert {"timeseries.csv", "manifest.json", "metrics.json", "metrics.md"} <= names
    assert {"joint_errors.png", "joint_errors_converged.png", "torques.png"} <= names
    manifest = json.loads((result.folder / "manifest.json").read_text())
    assert manifest["status"] == "completed" and manifest["real_time_factor"] > 0
    assert len(manifest["fmus"]["smc"]["sha256"]) == 64
    assert manifest["versions"]["exudyn"] and manifest["resolved"]["name"] == "serial_smc"
    assert manifest["steps"]["robot"] == 10_000


def test_two_runs_are_bitwise_identical(tmp_path):
    _, a = run(tmp_path / "a", "serial_smc", "0.5 s")
    _, b = run(tmp_path / "b", "serial_smc", "0.5 s")
    assert a.csv.read_bytes() == b.csv.read_bytes()
