"""FmuUnit on the exported FMUs: bit-exact closed loops, a second importer, state, errors.

    python plant --e--> [FMU controller] --tau--> python plant      (h == dt, 1000 steps)

The same loop closed around StepFunction.evaluate must give the same float64 outputs, bit for
bit (fmpy through FmuUnit), and within 1e-12 through libcosim (a second, independent importer).
"""

from __future__ import annotations

import numpy as np
import pytest
from fmu_testlib import FeedbackPlant, closed_loop, make_test_pi, reference_run, step_functions

from controllers.spec import unpack
from cosim.errors import CosimError
from cosim.units.fmu import FmiCallError, FmuUnit
from fmus.build import build_fmu
from fmus.model_description import variables

STEPS = step_functions()
CASES = [(name, v) for name in STEPS for v in (2, 3)]
DT_NS = 1_000_000


@pytest.fixture
def pi_unit(built, request):
    """A started FmuUnit of the test controller; FMI version from the test parameter."""
    step, path = built("test_pi", request.param)
    unit = FmuUnit("pi", path, feedthrough=True)
    unit.setup({}, 0)
    unit.start()
    yield step, unit
    unit.end()


def _run(unit: FmuUnit, step, k0: int, n: int, plant: FeedbackPlant) -> np.ndarray:
    ys = np.zeros((n, step.n_y))
    for i, k in enumerate(range(k0, k0 + n)):
        unit.set_inputs(unpack(step.inputs, plant.inputs(k)))
        unit.do_step(k * DT_NS, DT_NS)
        ys[i] = unit.get_outputs()["tau"]
        plant.advance(ys[i])
    return ys


@pytest.mark.parametrize(("name", "version"), CASES)
def test_closed_loop_is_bit_identical_to_casadi(built, name, version):
    step, path = built(name, version)
    fmu = closed_loop(step, path, 1000)
    ref = reference_run(step, 1000)
    assert np.all(np.isfinite(ref)) and np.any(ref != 0.0)
    assert np.array_equal(fmu, ref)


@pytest.mark.parametrize("version", [2, 3])
def test_describe_maps_structured_names_to_vector_ports_with_units(built, version):
    step, path = built("test_pi", version)
    d = FmuUnit("pi", path, feedthrough=True).describe()
    assert [(p.name, p.size, p.unit) for p in d.inputs] == [("e", 2, "rad")]
    assert [(p.name, p.size, p.unit) for p in d.outputs] == [("tau", 2, "N.m")]
    # the outputs are initial="calculated" (computed in initialisation mode): they take no
    # start value, unlike an output with initial="exact" (FMI 2.0 2.2.7, FMI 3.0 2.4.7.5)
    assert [p.name for p in d.parameters] == [p.name for p in step.parameters]
    assert d.parameter("dt").start == (1e-3,) and d.parameter("dt").unit == "s"
    assert d.feedthrough and d.info["guid"]


@pytest.mark.parametrize(("name", "version"), [(n, 2) for n in STEPS])
def test_libcosim_gives_the_same_closed_loop(built, name, version):
    """libcosim (FMI Library + its own master) as the second importer. libcosimpy 0.0.6
    rejects FMI 3.0 FMUs ('Unsupported FMI version'), so FMI 3 is covered by the C host."""
    lc = pytest.importorskip("libcosimpy.CosimExecution")
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    step, path = built(name, version)
    dt = float(step.default_parameters()[0])
    execution = lc.CosimExecution.from_step_size(round(dt * 1e9))
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name="c"))
    override = CosimManipulator.create_override()
    observer = CosimObserver.create_last_value()
    execution.add_manipulator(override)
    execution.add_observer(observer)
    vs = variables(step)
    u_vr = [v.value_reference for v in vs if v.causality == "input"]
    y_vr = [v.value_reference for v in vs if v.causality == "output"]
    plant, n = FeedbackPlant(step, dt), 1000
    ys = np.zeros((n, step.n_y))
    for k in range(n):
        assert override.slave_real_values(index, u_vr, list(plant.inputs(k)))
        assert execution.step(1)
        ys[k] = observer.last_real_values(index, y_vr)
        plant.advance(ys[k])
    assert np.max(np.abs(ys - reference_run(step, n))) <= 1e-12


@pytest.mark.parametrize("pi_unit", [2, 3], indirect=True)
def test_state_restore_continues_bit_identically(pi_unit):
    step, unit = pi_unit
    plant = FeedbackPlant(step, 1e-3)
    _run(unit, step, 0, 300, plant)
    saved_plant = (plant.q.copy(), plant.qd.copy(), plant.y.copy())
    state = unit.save_state()
    first = _run(unit, step, 300, 300, plant)
    unit.restore_state(state)
    plant.q, plant.qd, plant.y = (a.copy() for a in saved_plant)
    again = _run(unit, step, 300, 300, plant)
    assert np.array_equal(first, again)
    assert np.array_equal(first, reference_run(step, 600)[300:])


@pytest.mark.parametrize("pi_unit", [2, 3], indirect=True)
def test_serialized_state_moves_to_another_instance(built, pi_unit):
    step, unit = pi_unit
    plant = FeedbackPlant(step, 1e-3)
    _run(unit, step, 0, 250, plant)
    blob = unit.serialize_state(unit.save_state())
    other = FmuUnit("copy", unit.path, feedthrough=True)
    try:
        other.setup({}, 0)
        other.start()
        other.restore_state(other.deserialize_state(blob))
        snapshot = (plant.q.copy(), plant.qd.copy(), plant.y.copy())
        a = _run(unit, step, 250, 200, plant)
        plant.q, plant.qd, plant.y = snapshot
        b = _run(other, step, 250, 200, plant)
    finally:
        other.end()
    assert np.array_equal(a, b)


@pytest.mark.parametrize("pi_unit", [2, 3], indirect=True)
def test_foreign_or_damaged_state_blob_is_rejected(built, pi_unit, tmp_path):
    step, unit = pi_unit
    version = unit.fmi_version
    alien = FmuUnit("alien", build_fmu(make_test_pi(kp=1.25), version), feedthrough=True)
    try:
        alien.setup({}, 0)
        alien.start()
        alien_blob = alien.serialize_state(alien.save_state())
    finally:
        alien.end()
    name = "fmi2DeSerializeFMUstate" if version == 2 else "fmi3DeserializeFMUState"
    own = unit.serialize_state(unit.save_state())
    for blob, reason in ((alien_blob, "another model"), (b"X" + own[1:], "magic"),
                         (own[:-8], "size")):  # fmt: skip
        with pytest.raises(FmiCallError, match=reason) as info:
            unit.deserialize_state(blob)
        assert info.value.function == name
        assert info.value.status_name == f"fmi{version}Error"


@pytest.mark.parametrize("pi_unit", [2, 3], indirect=True)
def test_reset_returns_to_the_initial_outputs_and_replays(pi_unit):
    step, unit = pi_unit
    initial = unit.get_outputs()["tau"]
    first = _run(unit, step, 0, 200, FeedbackPlant(step, 1e-3))
    assert np.any(unit.get_outputs()["tau"] != initial)
    unit.reset()
    assert np.array_equal(unit.get_outputs()["tau"], initial)
    assert np.array_equal(_run(unit, step, 0, 200, FeedbackPlant(step, 1e-3)), first)


@pytest.mark.parametrize("pi_unit", [2, 3], indirect=True)
def test_sampling_fires_every_sample_in_the_step_and_holds_between(pi_unit):
    """doStep(t, h) fires the samples t <= k dt < t + h with the inputs set at t."""
    step, unit = pi_unit
    p = step.default_parameters()
    e = np.array([0.3, -0.1])
    unit.set_inputs({"e": e})
    unit.do_step(0, 3 * DT_NS)  # three samples, k = 0, 1, 2
    xi = np.zeros(2)
    for _ in range(3):
        y, xi = step.evaluate(e, xi, p)
    assert np.array_equal(unit.get_outputs()["tau"], y)
    unit.do_step(3 * DT_NS, DT_NS // 2)  # k = 3 at t = 3 ms fires
    y3, xi = step.evaluate(e, xi, p)
    assert np.array_equal(unit.get_outputs()["tau"], y3)
    unit.do_step(3 * DT_NS + DT_NS // 2, DT_NS // 2)  # (3.5 ms, 4 ms): no sample, output holds
    assert np.array_equal(unit.get_outputs()["tau"], y3)


@pytest.mark.parametrize("pi_unit", [2, 3], indirect=True)
def test_wrong_communication_point_raises_naming_function_and_status(pi_unit):
    _, unit = pi_unit
    unit.do_step(0, DT_NS)
    with pytest.raises(FmiCallError, match="communication point") as info:
        unit.do_step(5 * DT_NS, DT_NS)
    v = unit.fmi_version
    assert info.value.function == f"fmi{v}DoStep"
    assert info.value.status_name == f"fmi{v}Error"
    assert isinstance(info.value, CosimError)


@pytest.mark.parametrize("pi_unit", [2, 3], indirect=True)
def test_nan_output_raises_naming_function_and_status(pi_unit):
    _, unit = pi_unit
    unit.set_inputs({"e": np.array([np.nan, 0.0])})
    with pytest.raises(FmiCallError, match="non-finite output tau") as info:
        unit.do_step(0, DT_NS)
    assert info.value.function == f"fmi{unit.fmi_version}DoStep"
    assert f"fmi{unit.fmi_version}DoStep returned fmi{unit.fmi_version}Error" in str(info.value)


@pytest.mark.parametrize("version", [2, 3])
def test_parameters_and_start_values_are_applied_at_setup(built, version):
    step, path = built("test_pi", version)
    unit = FmuUnit("pi", path, feedthrough=True, start_values={"e": [0.2, 0.4]})
    try:
        unit.setup({"kp": np.array([1.5])}, 0)
        unit.start()
        unit.do_step(0, DT_NS)
        p = step.default_parameters()
        p[1] = 1.5
        y, _ = step.evaluate(np.array([0.2, 0.4]), np.zeros(2), p)
        assert np.array_equal(unit.get_outputs()["tau"], y)
        with pytest.raises(FmiCallError, match="dt"):  # fixed parameter after initialization
            real = "Real" if version == 2 else "Float64"
            unit._api.set(real, *_vr_values(unit, 4, 2e-3), 1)
    finally:
        unit.end()
    unit.end()  # idempotent, never raises


def _vr_values(unit: FmuUnit, vr: int, value: float):
    from ctypes import c_double, c_uint

    return (c_uint * 1)(vr), 1, (c_double * 1)(value)


@pytest.mark.parametrize("version", [2, 3])
def test_master_reports_an_fmu_failure_as_unit_error(built, version):
    """An FMI error inside a run stops the master with UnitError(unit, time, FMI call): a NaN
    reaching the controller at 3 ms fails fmiDoStep there; a NaN initial input fails already
    at the end of initialisation (the FMU computes its outputs there), before any step."""
    execution = pytest.importorskip("cosim.execution")
    from mock_units import MockUnit

    from cosim.errors import UnitError
    from cosim.system import SystemStructure

    _, path = built("test_pi", version)
    system = SystemStructure()
    nan_from_3ms = MockUnit(
        "src", outputs={"y": 2}, fn=lambda t, u: {"y": [0.0 if t < 3e-3 else np.nan, 0.0]}
    )
    system.add(nan_from_3ms, DT_NS)
    system.add(FmuUnit("pi", path, feedthrough=True), DT_NS)
    system.connect("src", "y", "pi", "e")
    run = execution.Execution(system, 0, 10 * DT_NS)
    with pytest.raises(UnitError, match=f"fmi{version}DoStep returned fmi{version}Error") as info:
        run.run()
    assert info.value.unit == "pi" and info.value.time_s == 0.003

    system = SystemStructure()
    system.add(
        FmuUnit("pi", path, feedthrough=True), DT_NS, initial_inputs={"e": np.array([np.nan, 0.0])}
    )
    run = execution.Execution(system, 0, 10 * DT_NS)
    exit_init = f"fmi{version}ExitInitializationMode returned fmi{version}Error"
    with pytest.raises(UnitError, match=exit_init + ".*non-finite output") as info:
        run.run()
    assert info.value.unit == "pi" and info.value.time_s == 0.0


@pytest.mark.parametrize("version", [2, 3])
def test_start_time_off_grid_fires_the_next_grid_sample(built, version):
    """Started at 2.5 ms, the first sample is t_3 = 3 ms, fired by doStep(2.5 ms, 1 ms); until
    then the outputs hold those computed at initialisation (the state has not advanced)."""
    step, path = built("test_pi", version)
    unit = FmuUnit("pi", path, feedthrough=True, start_values={"e": [0.1, 0.2]})
    e, p = np.array([0.1, 0.2]), step.default_parameters()
    y0, xi1 = step.evaluate(e, np.zeros(2), p)
    y1, _ = step.evaluate(e, xi1, p)
    try:
        unit.setup({}, 2_500_000)
        unit.start()
        assert np.array_equal(unit.get_outputs()["tau"], y0)
        unit.do_step(2_500_000, DT_NS // 4)  # [2.5, 2.75) ms: no sample
        assert np.array_equal(unit.get_outputs()["tau"], y0)
        unit.do_step(2_750_000, DT_NS)  # [2.75, 3.75) ms: t_3
        assert np.array_equal(unit.get_outputs()["tau"], y0)
        unit.do_step(3_750_000, DT_NS)  # [3.75, 4.75) ms: t_4, from the state after t_3
        assert np.array_equal(unit.get_outputs()["tau"], y1) and not np.array_equal(y1, y0)
    finally:
        unit.end()


@pytest.mark.parametrize("pi_unit", [2, 3], indirect=True)
def test_accumulated_float_time_neither_skips_nor_repeats_samples(pi_unit):
    """t advanced by repeated t += 1e-3 drifts off k * 1e-3; still one sample per step."""
    step, unit = pi_unit
    api, t, n = unit._fmi, 0.0, 5000
    e = np.array([0.05, -0.03])
    unit.set_inputs({"e": e})
    unit.get_outputs()  # flushes the inputs
    xi, p = np.zeros(2), step.default_parameters()
    for _ in range(n):
        api.do_step(t, 1e-3)
        t += 1e-3
    assert t != n * 1e-3  # the drift this test is about
    for _ in range(n):
        y, xi = step.evaluate(e, xi, p)
    assert np.array_equal(unit.get_outputs()["tau"], y)
