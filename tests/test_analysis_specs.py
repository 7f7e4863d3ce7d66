"""Metric and plot settings have one definition (cosim.analysis_specs): the scenario schema is
MetricSpec / PlotSpec, the wiring and the pre-flight run check_metric / check_plot, and the
analysis computes from the very objects the loader made. The cases are generated from the
dataclass fields, so a setting added there is covered here without an edit."""

from __future__ import annotations

import dataclasses
import textwrap

import pytest
import yaml

from cosim.analysis_specs import MetricSpec, PlotSpec
from cosim.errors import ScenarioError
from cosim.metrics import compute_metrics
from cosim.recording import read_csv
from cosim.run import run_plan
from cosim.scenario.apply import plan_scenario
from cosim.scenario.loader import load_scenario

BASE = {
    "name": "specs",
    "time": {"stop": "50 ms"},
    "units": {"ref": {"kind": "sinusoid", "options": {"size": 2}}},
    "metrics": {"m": {"signal": "ref.y", "window": ["10 ms"], "stats": ["rms"]}},
    "plots": {"p": {"signals": ["ref.y"], "window": ["10 ms", "40 ms"]}},
}
SECTIONS = {"metrics": ("m", MetricSpec), "plots": ("p", PlotSpec)}


def settings(cls: type) -> list[str]:
    return [f.name for f in dataclasses.fields(cls) if not f.metadata.get("key")]


def write(tmp_path, data: dict):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def changed(section: str, key: str, value) -> dict:
    data = yaml.safe_load(yaml.safe_dump(BASE))
    name, _ = SECTIONS[section]
    data[section][name][key] = value
    return data


def test_the_loaded_sections_are_the_analysis_specs_named_by_their_keys(tmp_path):
    scenario, _, problems = load_scenario(write(tmp_path, BASE))
    assert not problems
    metric, plot = scenario.metrics["m"], scenario.plots["p"]
    assert type(metric) is MetricSpec and type(plot) is PlotSpec
    assert (metric.name, metric.start, metric.stop, metric.stats) == ("m", 0.01, None, ("rms",))
    assert (plot.name, plot.start, plot.stop, plot.signals) == ("p", 0.01, 0.04, ("ref.y",))


def test_the_analysis_computes_from_the_loaded_spec(tmp_path):
    plan = plan_scenario(write(tmp_path, BASE))
    result = run_plan(plan, tmp_path / "out", progress=False)
    direct = compute_metrics(read_csv(result.csv), [plan.scenario.metrics["m"]])
    assert result.metrics == direct and direct["m"]["window"][0] == 0.01


@pytest.mark.parametrize(
    ("section", "key"), [(s, k) for s, (_, cls) in SECTIONS.items() for k in settings(cls)]
)
def test_every_setting_is_a_checked_scenario_key(tmp_path, section, key):
    """A mapping is no value of any setting: refused at load, at the setting's key path."""
    _, _, problems = load_scenario(write(tmp_path, changed(section, key, {"x": 1})))
    name, _ = SECTIONS[section]
    assert [p.path for p in problems] == [f"{section}.{name}.{key}"], problems


@pytest.mark.parametrize("section", SECTIONS)
def test_the_name_is_the_key_not_a_setting(tmp_path, section):
    _, _, problems = load_scenario(write(tmp_path, changed(section, "name", "other")))
    name, _ = SECTIONS[section]
    assert len(problems) == 1 and problems[0].path == f"{section}.{name}.name"
    assert "unknown key 'name'" in problems[0].message


@pytest.mark.parametrize(
    ("section", "key", "value", "message"),
    [
        ("metrics", "window", ["1 ms", "2 ms", "3 ms"], "expected [start] or [start, stop]"),
        ("plots", "window", ["1 ms", "2 ms", "3 ms"], "expected [start] or [start, stop]"),
        ("plots", "window", ["30 ms", "20 ms"], "before start"),
        ("metrics", "components", [0, 2], "out of range 0..1"),
        ("plots", "labels", ["a", "b", "c"], "3 labels for 2 components"),
        ("metrics", "stats", ["median"], "expected one of 'mae'"),
        ("plots", "signals", [], "at least one signal"),
    ],
)
def test_settings_are_checked_before_anything_runs(tmp_path, section, key, value, message):
    """The wiring runs the analysis' own checks: `cosim validate` reports them all at once."""
    path = write(tmp_path, changed(section, key, value))
    with pytest.raises(ScenarioError) as err:
        plan_scenario(path)
    name, _ = SECTIONS[section]
    found = [p for p in err.value.problems if p.path.startswith(f"{section}.{name}.{key}")]
    assert found and message in found[0].message, err.value.problems


def test_the_yaml_of_the_readme_example_is_unchanged(tmp_path):
    """Scenario files keep their shape: a window of durations, lists for the per-component
    settings."""
    text = """
    name: specs
    time: {stop: 50 ms}
    units: {ref: {kind: sinusoid, options: {size: 2}}}
    metrics:
      m: {signal: ref.y, window: [10 ms], stats: [mae, rmse], scales: [1000, 1000],
          units: [mm, mm], labels: [X, Y], wrap_angles: [1], components: [0, 1]}
    """
    path = tmp_path / "s.yaml"
    path.write_text(textwrap.dedent(text))
    spec = plan_scenario(path).scenario.metrics["m"]
    assert spec.scales == (1000.0, 1000.0) and spec.labels == ("X", "Y")
    assert spec.wrap_angles == (1,) and spec.window == (10_000_000,)
