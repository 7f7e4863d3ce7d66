"""String (FMI 2 / 3) and Binary (FMI 3) variables as ports, through the master and the CSV.

fmpy 0.3.32's simulate_fmu records numbers and booleans only (its Recorder has no String or
Binary column), so the reference is read through its own `step_finished` hook: after every
step of fmpy.simulate_fmu, fmpy's FMU object's getString / getBinary of the same variables.
"""

from __future__ import annotations

import pytest
from test_fmu_import import reference, run_scenario
from thirdparty_build import build

from cosim.errors import ScenarioError
from cosim.scenario.apply import plan_scenario

TRICKY = 'say "hi",\nbye \\ ü'  # a quote, a comma, a newline, a backslash, non-ASCII


def _fmpy_texts(path, version: int, stop: float, step: float, start_values: dict):
    """(time, {name: value}) after every step of fmpy.simulate_fmu, read by fmpy's getString
    / getBinary (fmpy does not record these types itself)."""
    from fmpy import read_model_description

    md = read_model_description(str(path))
    wanted = {v.name: v for v in md.modelVariables if v.causality == "output"}
    texts = {n: v for n, v in wanted.items() if v.type in ("String", "Binary")}
    rows = []

    def after_step(time, recorder):
        fmu = recorder.fmu
        row = {}
        for name, v in texts.items():
            if v.type == "String":
                (value,) = fmu.getString([v.valueReference])
                row[name] = value.decode() if isinstance(value, bytes) else value
            else:
                (value,) = fmu.getBinary([v.valueReference])
                row[name] = bytes(value)
        rows.append((time, row))
        return True

    reference(path, stop, step, start_values=start_values, step_finished=after_step)
    return rows


@pytest.mark.parametrize("version", [2, 3])
def test_text_outputs_are_recorded_in_their_own_form_equal_to_fmpy(tmp_path, version):
    """str_out = str_in + str_par (feedthrough), label = "step <n>" (a state), FMI 3 bin_out
    = reversed bin_in + its length: in the CSV as quoted text and 0x.. bytes, one line per row,
    read back exactly, and equal to what fmpy's FMU gives at every output time."""
    path = build("texts", version)
    inputs = (
        "{str_in: "
        + '"'
        + TRICKY.replace("\\", "\\\\").replace("\n", "\\n").replace('"', '\\"')
        + '"'
    )
    inputs += ", bin_in: !!binary AQID}" if version == 3 else "}"
    units = f"  t:\n    kind: fmu\n    path: {path}\n    inputs: {inputs}\n"
    units += "    parameters: {str_par: '|par'}\n"
    rec = run_scenario(tmp_path, units, 0.5, 0.125)
    csv_text = (tmp_path / "out" / "timeseries.csv").read_text(encoding="utf-8")
    assert len(csv_text.splitlines()) == 1 + len(rec.time) == 6  # the newline is escaped
    assert '"say ""hi"",\\nbye \\\\ ü|par"' in csv_text
    got = rec.texts
    assert list(got["t.str_out"][:, 0]) == [TRICKY + "|par"] * 5
    assert list(got["t.label"][:, 0]) == [f"step {k}" for k in range(5)]
    starts: dict[str, object] = {"str_in": TRICKY, "str_par": "|par"}
    if version == 3:
        assert list(got["t.bin_out"][:, 0]) == [b"\x03\x02\x01\x03"] * 5
        assert ",0x03020103" in csv_text
        starts["bin_in"] = "010203"  # fmpy takes a Binary start value as hex
    ref = _fmpy_texts(path, version, 0.5, 0.125, starts)
    assert [t for t, _ in ref] == list(rec.time[1:])
    for k, (_, row) in enumerate(ref, start=1):
        for name, value in row.items():
            assert got[f"t.{name}"][k, 0] == value, (name, k)


@pytest.mark.parametrize("version", [2, 3])
def test_a_text_output_feeds_a_text_input(tmp_path, version):
    """a.str_out -> b.str_in (and FMI 3 a.bin_out -> b.bin_in): b sees a's value of the same
    instant (both are direct feedthrough), at every instant."""
    path = build("texts", version)
    units = (
        f"  a: {{kind: fmu, path: {path}, parameters: {{str_par: '-a'}}, inputs: {{str_in: x}}}}\n"
        f"  b: {{kind: fmu, path: {path}, parameters: {{str_par: '-b'}}}}\n"
    )
    links = "connections:\n  - a.str_out -> b.str_in\n"
    if version == 3:
        links += "  - a.bin_out -> b.bin_in\n"
    rec = run_scenario(tmp_path, units, 0.5, 0.125, links)
    assert list(rec.texts["b.str_out"][:, 0]) == ["x-a-b"] * len(rec.time)
    if version == 3:  # a: 02 01 02 (start 01 02); b: reversed, then the length
        assert list(rec.texts["b.bin_out"][:, 0]) == [b"\x02\x01\x02\x03"] * len(rec.time)


def _problems(tmp_path, units: str, extra: str) -> dict[str, str]:
    path = tmp_path / "s.yaml"
    path.write_text(f"time: {{stop: 1}}\nunits:\n{units}{extra}")
    with pytest.raises(ScenarioError) as err:
        plan_scenario(path, [build("texts", 3).parent.parent, tmp_path])
    return {p.path: p.message for p in err.value.problems}


def test_connections_between_text_and_other_types_are_refused_before_running(tmp_path):
    units = (
        f"  t: {{kind: fmu, path: {build('texts', 3)}}}\n"
        f"  i: {{kind: fmu, path: {build('integrator', 3)}}}\n"
        f"  s: {{kind: fmu, path: {build('stair', 3)}}}\n"
    )
    links = (
        "connections:\n  - t.str_out -> i.u\n  - s.counter -> t.str_in\n  - t.bin_out -> t.str_in\n"
    )
    found = _problems(tmp_path, units, links)
    assert found["connections[0]"] == (
        "type mismatch: t.str_out carries str, i.u expects float64: text (FMI String) "
        "connects only to its own type"
    )
    assert "s.counter carries int32, t.str_in expects str" in found["connections[1]"]
    assert "bytes (FMI Binary) connects only to its own type" in found["connections[2]"]


def test_npy_results_refuse_text_ports_before_running(tmp_path):
    units = f"  t: {{kind: fmu, path: {build('texts', 3)}}}\n"
    found = _problems(tmp_path, units, "record: {format: npy}\n")
    assert (
        "npy cannot hold text or bytes ports (t.str_out, t.label, t.bin_out"
        in found["record.format"]
    )
    found = _problems(tmp_path, units, "record: {format: npy, signals: [t.label]}\n")
    assert "t.label carries str values" in found["record.signals[0]"]
    found = _problems(tmp_path, units, "metrics: {m: {signal: t.label}}\n")
    assert any("t.label carries str values; metrics need numbers" in m for m in found.values())
