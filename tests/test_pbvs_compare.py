"""The chapter-5 controller comparison end to end (pbvs_case2.yaml, a short run of every variant):

    robot --pose--> camera --> akf --> ctrl (SMC | SN-SMC | BP-SMC | RBF-SMC) --force-->
      ^                                                                          |
      +----------- theta_d ------------ transformer <--------- theta -----------+

Every variant must converge: after the transient the pose error stays inside Theorem 1's
ultimate bound eps / gamma (section 5.5.3), the bound test_pbvs.py holds the plain SMC to.
The order of the controllers is not asserted (it is a result to report, not a requirement).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.compare import run_comparison, slug
from cosim.recording import read_csv
from cosim.run import run_plan
from cosim.scenario.apply import plan_scenario
from cosim.time import parse_duration

SCENARIOS = Path(__file__).parent.parent / "scenarios"
VARIANTS = ["RBF-SMC", "BP-SMC", "SN-SMC", "SMC"]


@pytest.fixture(scope="module")
def comparison(tmp_path_factory):
    """pbvs_case2.yaml for 5 s, its tables taken from 2 s on (the scenario's start at 10 s)."""
    folder = tmp_path_factory.mktemp("case2")
    short = folder / "case2_short.yaml"
    short.write_text(
        f"extends: {(SCENARIOS / 'pbvs_case2.yaml').resolve()}\n"
        "metrics:\n"
        "  pose_tracking: {window: [2 s]}\n"
        "  control_effort: {window: [2 s]}\n"
    )
    plan = plan_scenario(short, [SCENARIOS])
    results = run_comparison(plan, folder, progress=False, stop_ns=parse_duration("5 s"))
    return plan, folder, results


def test_every_variant_converges_inside_the_boundary_layer_bound(comparison):
    plan, _, results = comparison
    assert list(results) == VARIANTS
    for name, result in results.items():
        ctrl = plan.variants[name].system.units["ctrl"].unit.step
        par = {p.name: np.asarray(p.start) for p in ctrl.parameters}
        bound = par["eps"] / par["gamma"]
        late = read_csv(result.csv).window(2.0)
        err = late.signal("reference.y") - late.signal("robot.pose")
        worst = np.max(np.abs(err), axis=0)
        assert np.all(worst < bound), (name, worst, bound)


def test_tuned_variants_record_gains_inside_their_limits(comparison):
    plan, _, results = comparison
    for name in VARIANTS[:3]:
        ctrl = plan.variants[name].system.units["ctrl"].unit.step
        par = {p.name: np.asarray(p.start) for p in ctrl.parameters}
        rec = read_csv(results[name].csv)
        for gain in ("Kp", "Ki"):
            ratio = rec.signal(f"ctrl.{gain}_k") / par[gain]
            assert np.all((ratio >= par["gain_min"] - 1e-12) & (ratio <= par["gain_max"] + 1e-12))
        kp, ki = (rec.signal(f"ctrl.{g}_k") / par[g] for g in ("Kp", "Ki"))
        assert np.all(ki <= kp**2 * (1 + 1e-12))  # the damping box of tuned_smc.py


def test_comparison_tables_and_plots_name_every_variant(comparison):
    _, folder, _ = comparison
    table = (folder / "comparison.md").read_text()
    for metric in ("pose_tracking", "control_effort"):
        assert f"### {metric}" in table
    assert "n/a" not in table
    headers = [line for line in table.splitlines() if line.startswith("|") and "SMC" in line]
    assert headers and all(all(v in h for v in VARIANTS) for h in headers)
    for v in VARIANTS:
        assert (folder / slug(v) / "timeseries.csv").exists()
    assert (folder / "pose_errors.png").exists()


def test_sn_smc_stays_bounded_through_case_1s_late_run(tmp_path):
    """pbvs_case1's SN-SMC to 16 s: its Kp, Ki used to ratchet into a poorly damped pair (gamma:
    Kp 0.36 Kp0 under Ki 4 Ki0), the error grew from 10 s and the run failed at 15.345 s.
    Through the damping box it completes, the gains keep Ki / Ki0 <= (Kp / Kp0)^2, and from 10 s
    on the pose error stays inside Theorem 1's ultimate bound eps / gamma."""
    plan = plan_scenario(SCENARIOS / "pbvs_case1.yaml", [SCENARIOS]).variants["SN-SMC"]
    result = run_plan(plan, tmp_path, False, parse_duration("16 s"))
    ctrl = plan.system.units["ctrl"].unit.step
    par = {p.name: np.asarray(p.start) for p in ctrl.parameters}
    rec = read_csv(result.csv)
    assert rec.time[-1] > 15.9
    kp, ki = rec.signal("ctrl.Kp_k") / par["Kp"], rec.signal("ctrl.Ki_k") / par["Ki"]
    assert np.all(ki <= kp**2 * (1 + 1e-12))
    late = rec.window(10.0)
    worst = np.max(np.abs(late.signal("reference.y") - late.signal("robot.pose")), axis=0)
    assert np.all(worst < par["eps"] / par["gamma"]), worst
