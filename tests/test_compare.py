"""Comparison scenarios: variants planned up front, run into their own folders, tabulated."""

from __future__ import annotations

import json
import math
import textwrap

import pytest

from cosim.compare import run_comparison
from cosim.errors import ScenarioError
from cosim.scenario.apply import plan_scenario
from cosim.tables import format_number

BASE = """
name: cmp
time: {stop: 0.2 s, step: 1 ms}
units:
  ref:
    kind: sinusoid
    options: {size: 2}
    parameters: {amplitude: 1.0, omega: 31.41592653589793}
metrics:
  level: {signal: ref.y, stats: [rms]}
plots:
  wave: {signals: [ref.y]}
compare:
  variants:
    small: {units: {ref: {parameters: {amplitude: 1.0}}}}
    large: {units: {ref: {parameters: {amplitude: 3.0}}}}
  tables: [level]
  plots: [wave]
"""


def write(tmp_path, text):
    path = tmp_path / "cmp.yaml"
    path.write_text(textwrap.dedent(text))
    return path


def test_variants_run_and_are_tabulated(tmp_path):
    plan = plan_scenario(write(tmp_path, BASE))
    assert list(plan.variants) == ["small", "large"]
    results = run_comparison(plan, tmp_path / "out", progress=False)
    for name, amplitude in (("small", 1.0), ("large", 3.0)):
        comp = results[name].metrics["level"]["components"]
        # one whole period of A sin: RMS A / sqrt(2) (sampled at 1 ms, 201 samples)
        assert comp["1"]["rms"] == pytest.approx(amplitude / math.sqrt(2), rel=0.01)
        assert (tmp_path / "out" / name / "timeseries.csv").exists()
    table = (tmp_path / "out" / "comparison.md").read_text()
    header = next(line for line in table.splitlines() if "small" in line and "large" in line)
    assert header.index("small") < header.index("large")
    assert "n/a" not in table  # the metric's own stats (rms) are tabulated
    for name in ("small", "large"):
        rms = results[name].metrics["level"]["components"]["1"]["rms"]
        assert format_number(rms) in table
    summary = json.loads((tmp_path / "out" / "comparison.json").read_text())
    assert set(summary["metrics"]) == {"small", "large"}
    assert (tmp_path / "out" / "wave.png").exists()


def test_bad_variants_are_reported_before_running(tmp_path):
    text = BASE.replace("{amplitude: 3.0}", "{amplitud: 3.0}").replace(
        "tables: [level]", "tables: [lvl]"
    )
    with pytest.raises(ScenarioError) as err:
        plan_scenario(write(tmp_path, text))
    paths = [p.path for p in err.value.problems]
    assert "compare.tables[0]" in paths
    assert "compare.variants.large: units.ref.parameters.amplitud" in paths
