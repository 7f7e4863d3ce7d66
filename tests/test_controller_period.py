"""A controller's unit period is its sample period (issue defect 4): the period sets `dt`, and a
`parameters.dt` that says otherwise is a scenario error, not five samples per step."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.errors import ScenarioError
from cosim.scenario.apply import plan_scenario

SCENARIO = """time: {{stop: 20 ms, step: 1 ms}}
units:
  ctrl: {{kind: controller, controller: {name}, period: {period}{extra}}}
"""


def plan(tmp_path: Path, name: str, period: str, extra: str = ""):
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO.format(name=name, period=period, extra=extra))
    return plan_scenario(path)


@pytest.mark.parametrize(("name", "period", "dt"), [("smc", "5 ms", 0.005), ("pid", "2 ms", 0.002)])
def test_the_period_sets_dt(tmp_path, name, period, dt):
    entry = plan(tmp_path, name, period).system.units["ctrl"]
    (port,) = [p for p in entry.description.parameters if p.name == "dt"]
    assert port.start_value()[0] == dt
    assert entry.period_ns == round(dt * 1e9)


def test_a_derived_default_follows_the_period(tmp_path):
    """rbf_smc's force scale U_n = 2 m_n P_n / T^2 is computed with the period's T."""
    slow = plan(tmp_path, "rbf_smc", "40 ms").system.units["ctrl"].description.parameters
    fast = plan(tmp_path, "rbf_smc", "20 ms").system.units["ctrl"].description.parameters
    (u_slow,) = [p.start_value() for p in slow if p.name == "force_scale"]
    (u_fast,) = [p.start_value() for p in fast if p.name == "force_scale"]
    np.testing.assert_allclose(u_fast, 4.0 * u_slow)


def test_a_matching_dt_is_accepted_and_a_contradicting_one_is_an_error(tmp_path):
    plan(tmp_path, "smc", "5 ms", ", parameters: {dt: 0.005}")
    with pytest.raises(ScenarioError) as err:
        plan(tmp_path, "smc", "5 ms", ", parameters: {dt: 0.001}")
    (problem,) = err.value.problems
    assert problem.path == "units.ctrl.parameters.dt"
    assert "contradicts the unit's period (0.005 s)" in problem.message
