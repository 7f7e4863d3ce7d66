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


FAILING = """
name: cmp_fail
time: {stop: 0.1 s, step: 1 ms}
units:
  src: {kind: table, options: {file: good.csv}}
  robot: {kind: serial_robot}
connections:
  - src.y -> robot.tau_d
metrics:
  level: {signal: src.y, stats: [rms]}
compare:
  variants:
    first: {}
    broken: {units: {src: {options: {file: bad.csv}}}}
    last: {}
  tables: [level]
"""


def _torque_table(path, jump_at: float | None):
    rows = ["time,a,b,c,d,e,f"]
    for k in range(11):
        t = 0.01 * k
        value = "1e308" if jump_at is not None and t >= jump_at - 1e-12 else "0.1"
        rows.append(",".join([f"{t:.2f}"] + [value] * 6))
    path.write_text("\n".join(rows) + "\n")


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_failing_variant_does_not_stop_the_others(tmp_path, jobs):
    from cosim.errors import UnitError

    _torque_table(tmp_path / "good.csv", None)
    _torque_table(tmp_path / "bad.csv", 0.05)  # the slope to 1e308 overflows: torque not finite
    plan = plan_scenario(write(tmp_path, FAILING))
    with pytest.raises(UnitError) as err:
        run_comparison(plan, tmp_path / "out", progress=False, jobs=jobs)
    assert err.value.unit == "src"
    out = tmp_path / "out"
    for name in ("first", "last"):  # the variant after the failed one ran too
        manifest = json.loads((out / name / "manifest.json").read_text())
        assert manifest["status"] == "completed"
    broken = json.loads((out / "broken" / "manifest.json").read_text())
    assert broken["status"] == "failed"
    table = (out / "comparison.md").read_text()
    assert "Variants: first, last." in table
    assert "Failed: broken: unit 'src' failed" in table
    summary = json.loads((out / "comparison.json").read_text())
    assert set(summary["metrics"]) == {"first", "last"}
    assert summary["failed"]["broken"] == str(err.value)


def test_the_cli_shows_the_completed_variants_then_the_failure(tmp_path, capsys):
    from cosim.cli import main

    _torque_table(tmp_path / "good.csv", None)
    _torque_table(tmp_path / "bad.csv", 0.05)
    scenario = write(tmp_path, FAILING)
    code = main(["run", str(scenario), "-o", str(tmp_path / "out"), "-q"])
    captured = capsys.readouterr()
    assert code == 1
    assert "| Component | Index | first | last |" in captured.out
    assert "unit 'src' failed at t = 0.04 s" in captured.err
