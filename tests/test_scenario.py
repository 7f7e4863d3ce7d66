"""Scenario files: strict schema, every problem reported at once with its key path."""

from __future__ import annotations

import textwrap

import pytest

from cosim.errors import ScenarioError
from cosim.recording import read_csv
from cosim.run import run_plan
from cosim.scenario.apply import plan_scenario

GOOD = """
name: signals
time: {start: 0 s, stop: 0.2 s, step: 1 ms}
units:
  ref:
    kind: sinusoid
    options: {size: 2}
    parameters: {amplitude: [1.0, 2.0], omega: 31.41592653589793}
  hold:
    kind: constant
    period: 34.483 ms
    options: {size: 2}
    parameters: {value: 0.5}
connections: []
record: {period: 1 ms}
metrics:
  ref_rms: {signal: ref.y, stats: [rms]}
"""


def write(tmp_path, text, name="s.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def problems_of(path):
    with pytest.raises(ScenarioError) as err:
        plan_scenario(path)
    return err.value.problems


def test_good_scenario_plans_and_runs(tmp_path):
    plan = plan_scenario(write(tmp_path, GOOD))
    assert plan.system.units["hold"].period_ns == 34_483_000
    result = run_plan(plan, tmp_path / "out", progress=False)
    rec = read_csv(result.csv)
    assert rec.time[1] == 0.001 and len(rec) == 201
    # RMS of amplitude A over one whole period (omega = 10 pi rad/s, 0.2 s) is A / sqrt(2)
    comp = result.metrics["ref_rms"]["components"]
    assert list(comp.values())[1]["rms"] == pytest.approx(2 / 2**0.5, rel=0.01)
    manifest = (result.folder / "manifest.json").read_text()
    assert '"status": "completed"' in manifest and "real_time_factor" in manifest


def test_schema_problems_are_reported_together_before_wiring(tmp_path):
    bad = GOOD.replace("omega: 31.41592653589793", "omega: 31.41592653589793, omegaa: 1").replace(
        "0.2 s", "3 parsecs"
    )
    bad = bad.replace("kind: constant", "kind: konstant").replace("record: {", "recrd: {")
    paths = {p.path for p in problems_of(write(tmp_path, bad))}
    # the bad duration and the unknown key together; the unknown kind and parameter are wiring
    # problems, reported once the schema is clean (test_semantic_problems_together)
    assert paths == {"time.stop", "recrd"}


def test_semantic_problems_together(tmp_path):
    bad = GOOD.replace("omega: 31.41592653589793", "omega: 31.41592653589793, omegaa: 1").replace(
        "kind: constant", "kind: konst"
    )
    bad = bad.replace(
        "connections: []",
        "connections:\n  - ref.y -> nobody.u\n  - ref.nothing -> ref.y\n  - ref.y",
    )
    problems = problems_of(write(tmp_path, bad))
    by_path: dict[str, str] = {}
    for p in problems:
        by_path[p.path] = by_path.get(p.path, "") + " | " + p.message
    assert "unknown parameter 'omegaa'" in by_path["units.ref.parameters.omegaa"]
    assert "unknown kind 'konst'" in by_path["units.hold.kind"]
    assert "unknown unit 'nobody'" in by_path["connections[0]"]
    assert "no output named 'nothing'" in by_path["connections[1]"]
    assert "expected 'unit.port -> unit.port'" in by_path["connections[2]"]
    assert all(str(tmp_path / "s.yaml") == p.file for p in problems)


def test_vector_size_mismatch(tmp_path):
    text = GOOD.replace("amplitude: [1.0, 2.0]", "amplitude: [1.0, 2.0, 3.0]")
    text = text.replace("parameters: {value: 0.5}", "parameters: {value: 0.5}\n    inputs: {}")
    text = text.replace(
        "options: {size: 2}\n    parameters: {value", "options: {size: 3}\n    parameters: {value"
    )
    text = text.replace("connections: []", "connections:\n  - {src: hold.y, dst: ref.y}")
    msgs = " | ".join(str(p) for p in problems_of(write(tmp_path, text)))
    assert "units.ref.parameters.amplitude: expected 1 or 2 values, got 3" in msgs
    assert "connections[0]: unit 'ref': no input named 'y'" in msgs


def test_missing_fmu(tmp_path):
    text = GOOD.replace("  hold:", "  ctrl: {kind: fmu, path: missing.fmu}\n  hold:")
    (problem,) = problems_of(write(tmp_path, text))
    assert problem.path == "units.ctrl.path"
    assert "file not found: 'missing.fmu'" in problem.message


def test_bad_duration_and_wrong_type(tmp_path):
    text = GOOD.replace("period: 34.483 ms", "period: fast").replace("stop: 0.2 s", "stop: [1]")
    problems = problems_of(write(tmp_path, text))
    assert {p.path for p in problems} == {"units.hold.period", "time.stop"}
    assert all("duration" in p.message for p in problems)


def test_extends_overrides_and_names_the_file(tmp_path):
    write(tmp_path, GOOD, "base.yaml")
    child = write(
        tmp_path,
        """
        extends: base.yaml
        name: child
        units:
          ref: {parameters: {omega: 7}}
        """,
        "child.yaml",
    )
    plan = plan_scenario(child)
    assert plan.scenario.name == "child"
    assert plan.system.units["ref"].parameters["omega"].tolist() == [7.0, 7.0]
    assert plan.system.units["ref"].parameters["amplitude"].tolist() == [1.0, 2.0]
    bad = write(tmp_path, "extends: base.yaml\nunits: {ref: {parameters: {x: 1}}}\n", "bad.yaml")
    (problem,) = problems_of(bad)
    assert problem.file.endswith("bad.yaml") and problem.path == "units.ref.parameters.x"
    base_bug = write(tmp_path, "extends: base.yaml\nname: ok\n", "c2.yaml")
    (tmp_path / "base.yaml").write_text(
        textwrap.dedent(GOOD).replace("omega: 31.41592653589793", "omeg: 5")
    )
    (problem,) = problems_of(base_bug)
    assert problem.file.endswith("base.yaml")


def test_empty_units_rejected(tmp_path):
    (problem,) = problems_of(write(tmp_path, "time: {stop: 1 s}\nunits: {}\n"))
    assert problem.path == "units"


def test_invalid_yaml_names_line(tmp_path):
    (problem,) = problems_of(write(tmp_path, "units:\n  a: [1, 2\n"))
    assert "line" in problem.message and "invalid YAML" in problem.message
