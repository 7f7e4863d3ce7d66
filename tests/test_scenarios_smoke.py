"""Every scenario in scenarios/ validates and runs for a short time (Drake hardware_sim style)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.recording import read_csv
from cosim.run import run_plan
from cosim.scenario.apply import plan_scenario
from cosim.time import parse_duration

SCENARIOS = sorted((Path(__file__).parent.parent / "scenarios").glob("*.yaml"))


def test_there_are_scenarios():
    assert SCENARIOS, "scenarios/ holds no scenario"


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_scenario_smoke_run(path, tmp_path):
    plan = plan_scenario(path)
    stop = min(plan.scenario.time.stop, plan.scenario.time.start + parse_duration("0.1 s"))
    plan.scenario.metrics.clear()  # windows of the full run may lie past a short run
    plan.scenario.plots.clear()
    result = run_plan(plan, tmp_path, progress=False, stop_ns=stop)
    rec = read_csv(result.csv)
    assert len(rec) > 1 and rec.time[-1] == pytest.approx(stop / 1e9)
    for name in rec.names:
        assert np.all(np.isfinite(rec.signal(name))), name
