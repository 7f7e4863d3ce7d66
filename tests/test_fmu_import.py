"""Third-party FMUs (built here from tests/thirdparty_fmus/*.c) through our master against
fmpy.simulate_fmu with the same step size, FMI 2 and FMI 3: equal at every output time.

    scenario.yaml --plan_scenario--> master (GaussSeidel) --CsvRecorder--> timeseries.csv
    the same .fmu --fmpy.simulate_fmu(step_size=h, output_interval=h)--> reference rows

The models are deterministic (fixed-step Euler inside the FMU), so equal means bit-equal; the
steps are binary fractions (1/8 s, 1/64 s) because fmpy steps by differences of n h, which
for h = 0.1 differ from 0.1 in the last bits.
"""

from __future__ import annotations

import logging
import re
import zipfile

import fmpy
import numpy as np
import pytest
from thirdparty_build import build
from thirdparty_models import MODELS

from cosim.errors import ScenarioError, WiringError
from cosim.execution import Execution
from cosim.recording import read_csv
from cosim.run import run_plan
from cosim.scenario.apply import plan_scenario
from cosim.system import SystemStructure
from cosim.units.fmi_calls import FmiCallError
from cosim.units.fmu import FmuUnit

BOTH = [2, 3]


def run_scenario(tmp_path, units: str, stop: float, step: float, extra: str = ""):
    """Write and run a scenario holding `units` (YAML text); the recorded Recording."""
    path = tmp_path / "s.yaml"
    path.write_text(f"time: {{stop: {stop}, step: {step}}}\nunits:\n{units}{extra}")
    plan = plan_scenario(path, [tmp_path, build("dahlquist", 2).parent.parent])
    result = run_plan(plan, tmp_path / "out", progress=False)
    return read_csv(result.csv)


def reference(path, stop: float, step: float, **kw):
    return fmpy.simulate_fmu(str(path), step_size=step, output_interval=step, stop_time=stop, **kw)


def rewritten(path, folder, xml=lambda x: x, drop: str | None = None):
    """A copy of FMU `path` in `folder` with its modelDescription passed through `xml` and
    the entries under `drop` left out."""
    out = folder / path.name
    with zipfile.ZipFile(path) as zin, zipfile.ZipFile(out, "w") as zout:
        for info in zin.infolist():
            if drop and info.filename.startswith(drop):
                continue
            data = zin.read(info)
            zout.writestr(info, xml(data) if info.filename == "modelDescription.xml" else data)
    return out


def _column(ref, name: str, size: int) -> np.ndarray:
    """fmpy's result for a port: the array variable (FMI 3) or its scalars `y[1]` .. (FMI 2)."""
    if name in ref.dtype.names:
        return np.asarray(ref[name], float)
    return np.stack([ref[f"{name}[{i}]"] for i in range(1, size + 1)], axis=1)


class Collect:
    """An observer keeping every output of every unit at every instant, as the units gave it
    (typed: no CSV in between)."""

    def __init__(self, signals):
        self.signals, self.rows, self.times = signals, [], []

    def start(self, execution):
        pass

    def observe(self, t_ns, execution):
        self.times.append(t_ns)
        self.rows.append({s: execution.value(*s.split(".")) for s in self.signals})

    def finish(self, execution, error):
        pass


def collect(system: SystemStructure, stop_ns: int, signals: list[str]) -> Collect:
    obs = Collect(signals)
    Execution(system, 0, stop_ns, [obs]).run()
    return obs


@pytest.mark.parametrize("version", BOTH)
@pytest.mark.parametrize("model", ["dahlquist", "bouncing", "statespace"])
def test_stateful_fmus_equal_fmpy_at_every_output_time(tmp_path, model, version):
    """Outputs that depend on no input are valid at t + h after doStep(t, h): no step shift
    (the old default `feedthrough: true` recorded a Dahlquist FMU one step early)."""
    spec = MODELS[model]
    path = build(model, version)
    units = f"  m: {{kind: fmu, path: {path}}}\n"
    rec = run_scenario(tmp_path, units, spec.stop, spec.step)
    ref = reference(path, spec.stop, spec.step)
    assert np.array_equal(rec.time, ref["time"])  # exact: n h is exact for binary fractions
    for name in FmuUnit("m", path).describe().outputs:
        got = rec.signals[f"m.{name.name}"]
        want = _column(ref, name.name, name.size).reshape(got.shape)
        assert np.any(want != want[0]), "the reference must move"
        assert np.array_equal(got, want), name.name


@pytest.mark.parametrize("version", BOTH)
def test_start_values_of_states_and_parameters_are_applied(tmp_path, version):
    """A bouncing ball's h and v (initial="exact" states) and e (tunable parameter)."""
    path = build("bouncing", version)
    units = (
        f"  ball:\n    kind: fmu\n    path: {path}\n    parameters: {{h: 2.0, v: 1.0, e: 0.5}}\n"
    )
    rec = run_scenario(tmp_path, units, 3.0, 1 / 64)
    ref = reference(path, 3.0, 1 / 64, start_values={"h": 2.0, "v": 1.0, "e": 0.5})
    assert rec.signals["ball.h"][0, 0] == 2.0
    assert np.array_equal(rec.signals["ball.h"][:, 0], ref["h"])
    assert np.array_equal(rec.signals["ball.bounces"][:, 0], ref["bounces"])
    assert ref["bounces"][-1] > 0


@pytest.mark.parametrize("version", BOTH)
def test_values_the_standard_does_not_let_be_set_are_refused_before_running(tmp_path, version):
    path = build("bouncing", version)
    scenario = tmp_path / "s.yaml"
    scenario.write_text(
        f"time: {{stop: 1}}\nunits:\n  ball:\n    kind: fmu\n    path: {path}\n"
        "    parameters: {der_v: 1.0, v_min: 0.2, time: 1.0, bounces: 1.5, hh: 1}\n"
    )
    with pytest.raises(ScenarioError) as err:
        plan_scenario(scenario, [path.parent])
    found = {p.path.rsplit(".", 1)[1]: p.message for p in err.value.problems}
    assert "initial='calculated'" in found["der_v"]
    assert "variability='constant'" in found["v_min"]
    assert "independent variable" in found["time"]
    assert "expected integers (int32)" in found["bounces"]
    assert "unknown parameter 'hh'" in found["hh"]
    with pytest.raises(
        Exception, match="cannot be set: causality='local' with initial='calculated'"
    ):
        FmuUnit("ball", path, start_values={"der_v": 1.0})


def _typed_values(version: int) -> dict[str, object]:
    spec = MODELS["feedthrough"]
    out: dict[str, object] = {}
    for v in spec.variables:
        if version in v.fmi and v.causality == "input" and v.type != "Enumeration":
            par = next(p for p in spec.variables if p.name == v.name.replace("_in", "_par"))
            out[v.name] = par.start if v.type != "Boolean" else False
    return out


@pytest.mark.parametrize("version", BOTH)
def test_every_variable_type_keeps_its_exact_value(version):
    """in + par for every numeric type (Int64 2**53 + 1 and UInt64 near 2**64 stay exact),
    xor for Boolean, Enumeration passed through, String/Binary parameters set (their length)."""
    path = build("feedthrough", version)
    inputs = _typed_values(version)
    starts = {"str_par": "hello, world", "enum_in": 3}
    if version == 3:
        starts["bin_par"] = b"\x00\x01\x02\x03\x04"
    unit = FmuUnit("ft", path, start_values={**inputs, **starts})
    desc = unit.describe()
    system = SystemStructure()
    system.add(unit, 125_000_000)
    outs = [f"ft.{p.name}" for p in desc.outputs]
    got = collect(system, 1_000_000_000, outs).rows[-1]
    fmpy_starts = {k: v.hex() if isinstance(v, bytes) else v for k, v in starts.items()}
    ref = reference(path, 1.0, 0.125, start_values={**inputs, **fmpy_starts})[-1]
    for name in outs:
        port = name.split(".")[1]
        assert got[name].dtype == np.dtype(desc.output(port).dtype), port
        assert got[name][0] == ref[port], port
        assert type(got[name][0].item()) is type(np.asarray(ref[port]).item()), port
    assert got["ft.str_len"][0] == 12 and got["ft.i32_out"][0] == -200000
    if version == 3:
        assert got["ft.i64_out"][0] == 2 * (2**53 + 1)
        assert got["ft.u64_out"][0] == (2 * 18446744073709551557) % 2**64
        assert got["ft.bin_len"][0] == 5 and got["ft.i8_out"][0] == -14
    assert got["ft.bool_out"][0] is np.True_ and got["ft.enum_out"][0] == 3


@pytest.mark.parametrize("version", BOTH)
def test_output_timing_per_port_from_model_structure(version):
    """integrator: x (dependencies="") is valid at t + h after doStep(t, h); du = gain u and
    sum = x + u depend on u: read at t after u(t) is set, before the step (y(t) = f(x(t), u(t))).
    Driven by a built-in sinusoid: x equals fmpy's; du(t) = 2.5 u(t) and sum(t) = x(t) + u(t)
    at the same instant. (fmpy records every output after doStep(t, h) at t + h with u(t) still
    held, so its sum at t + h is x(t + h) + u(t): a direct output one input sample late.)"""
    from cosim.system import Connection
    from cosim.units.signals import Sinusoid

    path = build("integrator", version)
    unit = FmuUnit("int", path)
    desc = unit.describe()
    assert desc.feedthrough and desc.state_outputs == ("x",)
    system = SystemStructure()
    params = {"amplitude": np.array([1.0]), "omega": np.array([2.0])}
    system.add(Sinusoid("u", 1, ""), 125_000_000, parameters=params)
    system.add(unit, 125_000_000)
    system.connections.append(Connection("u", "y", "int", "u"))
    obs = collect(system, 1_000_000_000, ["u.y", "int.x", "int.du", "int.sum"])
    u, x, du, total = (np.array([r[s][0] for r in obs.rows]) for s in obs.signals)
    t = np.array(obs.times) / 1e9
    signal = np.array(list(zip(t, u, strict=True)), dtype=[("time", float), ("u", float)])
    ref = reference(path, 1.0, 0.125, input=signal)
    assert np.any(np.diff(u) != 0)
    assert np.array_equal(x, ref["x"])
    assert np.array_equal(du, 2.5 * u)  # the gain from resources/gain.txt
    assert np.array_equal(total, ref["x"] + u)
    assert np.array_equal(ref["sum"][1:], ref["x"][1:] + u[:-1])  # fmpy's, one sample late


@pytest.mark.parametrize("version", BOTH)
def test_fmu_log_messages_reach_the_run_log_with_category_and_status(version, caplog):
    path = build("bouncing", version)
    unit = FmuUnit("ball", path, logging_on=True)
    system = SystemStructure()
    system.add(unit, 15_625_000)
    with caplog.at_level(logging.INFO, logger="cosim.fmu"):
        collect(system, 1_000_000_000, ["ball.h"])
    lines = [r.getMessage() for r in caplog.records if r.name == "cosim.fmu.ball"]
    assert lines and lines[0].startswith("[logEvents] OK: bounce 1 at t = 0.45")


@pytest.mark.parametrize("version", BOTH)
def test_an_fmu_missing_its_resources_fails_at_setup_with_its_message(version, tmp_path):
    path = build("integrator", version)
    bare = rewritten(path, tmp_path, drop="resources/")
    unit = FmuUnit("int", bare)
    with pytest.raises(
        FmiCallError, match=r"Instantiate.*cannot read the gain from .*resources/gain.txt"
    ):
        unit.setup({}, 0)


@pytest.mark.parametrize("version", BOTH)
def test_two_instances_of_one_fmu_file_do_not_interfere(version):
    path = build("dahlquist", version)
    system = SystemStructure()
    system.add(FmuUnit("a", path), 125_000_000, parameters={"k": np.array([1.0])})
    system.add(FmuUnit("b", path), 125_000_000, parameters={"k": np.array([2.0])})
    obs = collect(system, 2_000_000_000, ["a.x", "b.x"])
    for name, k in (("a", 1.0), ("b", 2.0)):
        ref = reference(path, 2.0, 0.125, start_values={"k": k})
        assert np.array_equal([r[f"{name}.x"][0] for r in obs.rows], ref["x"])


@pytest.mark.parametrize("version", BOTH)
def test_state_save_restore_serialize_and_reset_of_a_third_party_fmu(version):
    unit = FmuUnit("ball", build("bouncing", version))
    h = 15_625_000

    def run(k0: int, n: int) -> list[float]:
        out = []
        for k in range(k0, k0 + n):
            unit.do_step(k * h, h)
            out.append(float(unit.get_outputs()["h"][0]))
        return out

    try:
        unit.setup({}, 0)
        unit.start()
        run(0, 30)
        saved = unit.save_state()
        blob = unit.serialize_state(saved)
        first = run(30, 70)
        unit.restore_state(saved)
        assert run(30, 70) == first
        unit.restore_state(unit.deserialize_state(blob))
        assert run(30, 70) == first
        unit.reset()
        assert run(0, 100)[30:] == first
    finally:
        unit.end()


@pytest.mark.parametrize("version", BOTH)
def test_an_fmu_that_asks_to_stop_ends_the_run_terminated_where_fmpy_ends(tmp_path, version):
    """stair asks to terminate at 9 s (fmi2Discard + fmi2Terminated / terminateSimulation):
    the run ends `terminated` (not failed) naming the unit, its last row at 9 s, every row
    equal to fmpy's; the stair is not stepped again."""
    import json

    path = build("stair", version)
    units = f"  stair: {{kind: fmu, path: {path}, options: {{logging_on: true}}}}\n"
    rec = run_scenario(tmp_path, units, 10.0, 0.2)
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert manifest["status"] == "terminated"
    by = manifest["terminated_by"]
    assert by["unit"] == "stair" and "requested to terminate at 9 s" in by["reason"]
    assert "t_end reached" in by["reason"]  # the FMU's own log line (logging_on)
    ref = reference(path, 10.0, 0.2)
    assert ref["time"][-1] == 9.0 and rec.time[-1] == 9.0
    np.testing.assert_allclose(rec.time, ref["time"], rtol=0, atol=1e-12)
    assert np.array_equal(rec.signals["stair.counter"][:, 0], ref["counter"])


@pytest.mark.parametrize("version", BOTH)
def test_a_real_fmu_error_stays_a_failure(tmp_path, version):
    """Stepping from a time that is not the FMU's own is an error, not a stop request."""
    unit = FmuUnit("stair", build("stair", version))
    try:
        unit.setup({}, 0)
        unit.start()
        with pytest.raises(FmiCallError, match="communication point 1 is not the FMU's time 0"):
            unit.do_step(1_000_000_000, 200_000_000)
    finally:
        unit.end()


@pytest.mark.parametrize("version", BOTH)
def test_cosim_describe_shows_an_fmus_ports_types_timing_and_rules(version, capsys):
    from cosim.cli import main

    assert main(["describe", str(build("integrator", version))]) == 0
    text = capsys.readouterr().out
    sections: dict[str, dict[str, str]] = {}
    for line in text.splitlines():
        if not line.startswith("  "):
            rows = sections.setdefault(line.split(":")[0].split()[0], {})
        else:
            rows[line.split()[0]] = line
    assert "input, continuous" in sections["inputs"]["u"]
    x = sections["outputs"]["x"]
    assert "at t + dt (depends on no input)" in x and "start 0.0" in x
    assert "at t (depends on inputs)" in sections["outputs"]["du"]
    assert "initial exact" in sections["parameters"]["x"]  # a state's start value
    assert "initial='calculated'" in sections["not"]["gain"]
    assert main(["describe", str(build("feedthrough", version))]) == 0
    text = capsys.readouterr().out
    assert "i32_par        int32" in text and "str_par        str" in text
    assert main(["describe", "missing.fmu"]) == 2


def test_an_fmi2_fmu_feeds_an_fmi3_fmu_element_wise_at_another_period(tmp_path):
    """ss (FMI 2, 1/16 s) .y[2] -> int (FMI 3, 1/8 s) .u: int integrates gain * y2 sampled
    at its own steps; recomputed from fmpy's ss results, bit for bit."""
    ss, integ = build("statespace", 2), build("integrator", 3)
    units = (
        f"  ss: {{kind: fmu, path: {ss}, period: 0.0625}}\n"
        f"  int: {{kind: fmu, path: {integ}, period: 0.125}}\n"
    )
    rec = run_scenario(tmp_path, units, 2.0, 0.0625, "connections:\n  - ss.y[2] -> int.u\n")
    y2 = reference(ss, 2.0, 0.0625)["y[2]"]
    assert np.array_equal(rec.signals["ss.y"][:, 1], y2)
    x, h, want = 0.0, 0.125, []
    for k in range(len(rec.time)):
        want.append(x)
        if k % 2 == 0:  # int steps at k / 8 s, reading y2 there
            x = x + h * 2.5 * y2[k]
    x_rec = rec.signals["int.x"][:, 0]
    assert np.array_equal(x_rec[::2], np.array(want)[::2])  # at int's own instants
    assert np.array_equal(x_rec[1::2], x_rec[0:-1:2])  # held in between


def test_a_builtin_signal_feeds_one_element_of_an_fmu_input(tmp_path):
    """sig.y -> ss.u[2]; u[1] keeps its initial input 0.5: equal to fmpy given the same u."""
    ss = build("statespace", 2)
    units = (
        f"  ss:\n    kind: fmu\n    path: {ss}\n    inputs: {{u: [0.5, 0.0]}}\n"
        "  sig: {kind: sinusoid, parameters: {omega: 3.0}}\n"
    )
    rec = run_scenario(tmp_path, units, 2.0, 0.0625, "connections:\n  - sig.y -> ss.u[2]\n")
    u2 = rec.signals["sig.y"][:, 0]
    names = [("time", float), ("u[1]", float), ("u[2]", float)]
    signal = np.array([(t, 0.5, v) for t, v in zip(rec.time, u2, strict=True)], dtype=names)
    ref = reference(ss, 2.0, 0.0625, input=signal)
    assert np.any(u2 != 0)
    assert np.array_equal(rec.signals["ss.y"], _column(ref, "y", 2))


@pytest.mark.parametrize(
    ("connections", "message"),
    [
        (["ss.y[1:2] -> int.u"], "size mismatch: ss.y[1:2] has 2 values, int.u expects 1"),
        (["ss.y[3] -> int.u"], "ss.y[3]: y has 2 elements (1 .. 2)"),
        (["int.x -> ss.u[1]", "int.du -> ss.u[1]"], "input ss.u[1] is already connected"),
        (["int.x -> ss.u[2]", "ss.y -> ss.u"], "input ss.u is already connected"),
        (["ss.y[0] -> int.u"], "elements count from 1"),
    ],
)
def test_element_selections_are_checked_for_size_before_running(tmp_path, connections, message):
    ss, integ = build("statespace", 2), build("integrator", 3)
    path = tmp_path / "s.yaml"
    lines = "".join(f"  - {c}\n" for c in connections)
    path.write_text(
        f"time: {{stop: 1}}\nunits:\n  ss: {{kind: fmu, path: {ss}}}\n"
        f"  int: {{kind: fmu, path: {integ}}}\nconnections:\n{lines}"
    )
    with pytest.raises(ScenarioError) as err:
        plan_scenario(path, [ss.parent.parent])
    assert any(message in p.message for p in err.value.problems), err.value.problems


def test_a_typed_port_crossing_computers_is_refused_before_running(tmp_path):
    """The link's wire carries float64: an Int32 crossing partitions is refused, naming it."""
    stair, integ = build("stair", 2), build("integrator", 2)
    path = tmp_path / "s.yaml"
    path.write_text(
        f"time: {{stop: 1}}\nunits:\n  stair: {{kind: fmu, path: {stair}}}\n"
        f"  int: {{kind: fmu, path: {integ}}}\nconnections:\n  - stair.counter -> int.u\n"
        "partitions: {a: [stair], b: [int]}\n"
    )
    with pytest.raises(ScenarioError) as err:
        plan_scenario(path, [stair.parent.parent])
    (problem,) = [p for p in err.value.problems if "links carry float64" in p.message]
    assert "stair.counter is int32 and crosses from partition a to b" in problem.message


def test_an_fmi3_instantiation_token_mismatch_fails_at_setup_naming_the_call(tmp_path):
    path = build("dahlquist", 3)
    bad = rewritten(
        path,
        tmp_path,
        lambda xml: re.sub(rb'instantiationToken="[^"]+"', b'instantiationToken="{0}"', xml),
    )
    with pytest.raises(
        FmiCallError, match="fmi3InstantiateCoSimulation returned fmi3Error: .*mismatch"
    ):
        FmuUnit("d", bad).setup({}, 0)


def test_an_fmu_without_variable_steps_is_never_given_a_shorter_last_step(tmp_path):
    """canHandleVariableCommunicationStepSize="false": a run its period does not divide is
    refused before it starts (the master would otherwise shorten the last step)."""
    path = build("dahlquist", 2)
    flag = b'canHandleVariableCommunicationStepSize="'
    fixed = rewritten(path, tmp_path, lambda xml: xml.replace(flag + b'true"', flag + b'false"'))
    assert FmuUnit("d", fixed).describe().fixed_step
    assert not FmuUnit("d", path).describe().fixed_step
    system = SystemStructure()
    system.add(FmuUnit("d", fixed), 125_000_000)
    with pytest.raises(WiringError, match=r"does not divide the run .* \(fixed_step\)"):
        Execution(system, 0, 1_100_000_000)


def test_a_run_writes_the_fmus_log_into_its_results_folder(tmp_path):
    """logging_on: the ball's event messages land in results/fmu.log with the communication
    point, the unit, category and status; a run whose FMUs log nothing has no fmu.log."""
    path = build("bouncing", 3)
    units = f"  ball: {{kind: fmu, path: {path}, options: {{logging_on: true}}}}\n"
    run_scenario(tmp_path, units, 1.0, 1 / 64)
    lines = (tmp_path / "out" / "fmu.log").read_text().splitlines()
    assert lines[0] == "0.4375 s cosim.fmu.ball [logEvents] OK: bounce 1 at t = 0.452 s"
    quiet = tmp_path / "quiet"
    quiet.mkdir()
    run_scenario(quiet, f"  ball: {{kind: fmu, path: {path}}}\n", 1.0, 1 / 64)
    assert not (quiet / "out" / "fmu.log").exists()


@pytest.mark.parametrize("version", BOTH)
def test_recorded_csv_keeps_every_type_exact(tmp_path, version):
    """Through a scenario and the CSV: Int64 2**53 + 1 doubled and a UInt64 near 2**64 are
    written as exact integers, equal to fmpy's values; every column of the last row."""
    path = build("feedthrough", version)
    inputs = "{i32_in: 7, bool_in: true, enum_in: 3"
    inputs += ", i64_in: 9007199254740993, u64_in: 1}" if version == 3 else "}"
    units = f"  ft:\n    kind: fmu\n    path: {path}\n    inputs: {inputs}\n"
    run_scenario(tmp_path, units, 0.5, 0.125)
    header, *rows = (tmp_path / "out" / "timeseries.csv").read_text().splitlines()
    last = dict(zip(header.split(","), rows[-1].split(","), strict=True))
    starts = {"i32_in": 7, "bool_in": True, "enum_in": 3}
    if version == 3:
        starts |= {"i64_in": 9007199254740993, "u64_in": 1}
    ref = reference(path, 0.5, 0.125, start_values=starts)[-1]
    for column, text in last.items():
        if column == "time":
            continue
        want = ref[column.split(".")[1]]
        if isinstance(want, float | np.floating):
            assert float(text) == float(want), column
        else:
            assert int(text) == int(want), column
    if version == 3:
        assert last["ft.i64_out"] == str(2 * 9007199254740993)
        assert last["ft.u64_out"] == "18446744073709551558"
    assert last["ft.bool_out"] == "0"  # true xor true, written as 0 / 1
