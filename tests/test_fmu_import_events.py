"""Status handling and event mode of third-party FMUs (built from tests/thirdparty_fmus/).

- stepper: x integrates 1, so it equals the FMU's own time; `pieces` counts the doSteps it
  completed. FMI 2 fmi2Pending (an asynchronous step) is waited for through fmi2GetStatus; a
  Discard that is not a stop request is an error that says so (FMI 2 and 3); FMI 3 early
  return continues from lastSuccessfulTime, and is an error when it was not allowed.
- clocked: a periodic input clock (interval 0.5 s) in event mode; `ticks` counts activations.
  Closed form: ticks(t) = floor((t - shift) / interval) + 1 for t >= shift (a tick at t is
  handled at t: the recorded value is the one after it). fmpy 0.3.32 is no reference here: its
  simulate_fmu(use_event_mode=True) enters event mode only for input or FMU events and never
  calls fmi3SetClock, so it cannot drive input clocks (its doStep also raises on fmi2Pending).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_fmu_import import collect, reference, rewritten, run_scenario
from thirdparty_build import build

from cosim.system import SystemStructure
from cosim.units.fmi_calls import FmiCallError
from cosim.units.fmu import FmuFileError, FmuUnit

H = 125_000_000  # 1/8 s


def _run(unit: FmuUnit, stop_ns: int, period_ns: int = H, signals=("x", "pieces")):
    system = SystemStructure()
    system.add(unit, period_ns)
    obs = collect(system, stop_ns, [f"{unit.name}.{s}" for s in signals])
    return np.array(obs.times) / 1e9, obs


def test_fmi2_pending_steps_are_waited_for_through_fmi2getstatus():
    """Every step answers fmi2Pending, then 3 polls say Pending before the outcome: every
    step completes, x is the FMU's time at every instant, one doStep per step."""
    unit = FmuUnit("s", build("stepper", 2), start_values={"pending_polls": 3})
    t, obs = _run(unit, 1_000_000_000)
    assert [r["s.x"][0] for r in obs.rows] == list(t)
    assert [r["s.pieces"][0] for r in obs.rows] == list(range(len(t)))
    unit2 = FmuUnit("s", build("stepper", 2), start_values={"pending_polls": 3})
    unit2.setup({}, 0)
    try:
        unit2.start()
        unit2.do_step(0, H)
        assert unit2._fmi.pending_polls == 3
    finally:
        unit2.end()


@pytest.mark.parametrize("version", [2, 3])
def test_a_discarded_step_that_is_no_stop_request_is_an_error_saying_so(version):
    """h > h_max: the FMU discards the step without asking to end (FMI 2: fmi2Terminated
    false). The standard lets the importer retry smaller or treat it as an error; we do the
    latter, saying why, with the FMU's own message."""
    unit = FmuUnit("s", build("stepper", version), start_values={"h_max": 0.1})
    unit.setup({}, 0)
    try:
        unit.start()
        with pytest.raises(FmiCallError) as err:
            unit.do_step(0, H)
    finally:
        unit.end()
    text = str(err.value)
    assert text.startswith(f"fmi{version}DoStep returned fmi{version}Discard: ")
    assert "step size exceeds h_max: discarded" in text
    flag = "fmi2Terminated false, last successful time 0 s" if version == 2 else "terminate"
    assert f"without asking to end ({flag}" in text
    assert "does not retry with a smaller step" in text


def test_fmi3_early_return_continues_from_the_last_successful_time(tmp_path):
    """early_every = 0.3 s: the FMU returns early at 0.3, 0.6, 0.9 (mightReturnEarlyFromDoStep,
    so early return is allowed) and the unit steps on from there to the communication point.
    At every output time equal to fmpy.simulate_fmu(early_return_allowed=True), which also
    resumes from lastSuccessfulTime (its extra rows at 0.3, 0.6, 0.9 are left out)."""
    path = build("stepper", 3)
    units = f"  s: {{kind: fmu, path: {path}, parameters: {{early_every: 0.3}}}}\n"
    rec = run_scenario(tmp_path, units, 1.0, 0.125)
    ref = reference(path, 1.0, 0.125, start_values={"early_every": 0.3}, early_return_allowed=True)
    on_grid = np.isin(ref["time"], rec.time)
    assert sorted(set(ref["time"][~on_grid])) == pytest.approx([0.3, 0.6, 0.9])
    assert np.array_equal(ref["time"][on_grid], rec.time)
    assert np.array_equal(rec.signals["s.x"][:, 0], ref["x"][on_grid])
    assert np.array_equal(rec.signals["s.pieces"][:, 0], ref["pieces"][on_grid])
    assert rec.signals["s.pieces"][-1, 0] == 8 + 3  # 8 steps, 3 of them resumed once
    np.testing.assert_allclose(rec.signals["s.x"][:, 0], rec.time, rtol=0, atol=1e-15)


def test_an_early_return_that_was_not_allowed_is_an_error(tmp_path):
    """An FMU that does not declare mightReturnEarlyFromDoStep is instantiated with
    earlyReturnAllowed = false; one that returns early anyway fails the step, naming it."""
    flag = b'mightReturnEarlyFromDoStep="true"'
    path = rewritten(
        build("stepper", 3), tmp_path, lambda x: x.replace(flag, flag.replace(b"true", b"false"))
    )
    unit = FmuUnit("s", path, start_values={"early_every": 0.3, "ignore_allowed": True})
    assert not unit.early_return
    unit.setup({}, 0)
    try:
        unit.start()
        unit.do_step(0, H)  # 0 .. 0.125: no boundary inside
        unit.do_step(H, H)
        with pytest.raises(FmiCallError, match=r"returned early \(at 0.3 s\) although early"):
            unit.do_step(2 * H, H)
    finally:
        unit.end()


def _ticks(t: np.ndarray, interval: float, shift: float = 0.0) -> list[int]:
    return [math.floor((x - shift) / interval + 1e-9) + 1 if x >= shift else 0 for x in t]


@pytest.mark.parametrize("period_ns", [H, 200_000_000])
def test_a_periodic_input_clock_ticks_in_event_mode(period_ns):
    """Interval 0.5 s from t = 0. With steps of 1/8 s the ticks fall on communication points;
    with 0.2 s they fall inside steps, which the unit splits there (the FMU can vary its step).
    The count equals the closed form at every recorded instant."""
    unit = FmuUnit("c", build("clocked", 3))
    assert unit.event_mode and [c.name for c in unit.clocks] == ["tick"]
    t, obs = _run(unit, 2_000_000_000, period_ns, signals=("ticks",))
    got = [int(r["c.ticks"][0]) for r in obs.rows]
    assert got == _ticks(t, 0.5) and got[-1] == 5


@pytest.mark.parametrize("variability", ["constant", "fixed"])
def test_a_shifted_clock_first_ticks_at_its_shift(tmp_path, variability):
    path = rewritten(
        build("clocked", 3),
        tmp_path,
        lambda x: x.replace(
            b'intervalVariability="constant"',
            f'intervalVariability="{variability}" shiftDecimal="0.25"'.encode(),
        ),
    )
    t, obs = _run(FmuUnit("c", path), 2_000_000_000, signals=("ticks",))
    got = [int(r["c.ticks"][0]) for r in obs.rows]
    assert got == _ticks(t, 0.5, 0.25) and got[:2] == [0, 0] and got[2] == 1


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (b'causality="input"', b'causality="output"', "output clocks (the FMU decides when"),
        (b'intervalVariability="constant"', b'intervalVariability="countdown"', "countdown"),
        (b'intervalVariability="constant"', b'intervalVariability="triggered"', "triggered"),
        (b'intervalVariability="constant"', b'intervalVariability="tunable"', "tunable clocks"),
        (b'intervalDecimal="0.5"', b"", "not given as intervalDecimal is not supported"),
    ],
)
def test_clocks_that_stay_unsupported_are_refused_saying_what(tmp_path, old, new, message):
    clocked = build("clocked", 3)

    def edit(xml: bytes) -> bytes:
        assert old in xml
        return xml.replace(old, new, 1)

    path = rewritten(clocked, tmp_path, edit)
    with pytest.raises(FmuFileError) as err:
        FmuUnit("c", path)
    text = str(err.value)
    assert "clock 'tick' (" in text and message in text
    assert "supports input clocks with intervalVariability constant or fixed" in text


def test_a_clock_tick_inside_a_step_of_a_fixed_step_fmu_is_an_error_naming_both(tmp_path):
    """An FMU that cannot shorten its steps cannot be stopped at a tick inside one."""
    flag = b'canHandleVariableCommunicationStepSize="true"'
    path = rewritten(
        build("clocked", 3), tmp_path, lambda x: x.replace(flag, flag.replace(b"true", b"false"))
    )
    unit = FmuUnit("c", path)
    unit.setup({}, 0)
    try:
        unit.start()
        unit.do_step(0, 200_000_000)
        unit.do_step(200_000_000, 200_000_000)
        with pytest.raises(RuntimeError, match=r"a clock ticks at 0.5 s inside the step 0.4 s"):
            unit.do_step(400_000_000, 200_000_000)
    finally:
        unit.end()


def test_cosim_describe_lists_the_clocks_and_the_step_capabilities(capsys):
    from cosim.cli import main

    assert main(["describe", str(build("clocked", 3))]) == 0
    text = capsys.readouterr().out
    assert "  tick           input, periodic every 0.5 s from 0 s after the start" in text
    assert main(["describe", str(build("stepper", 3))]) == 0
    assert "early return yes" in capsys.readouterr().out
    assert main(["describe", str(build("stepper", 2))]) == 0
    assert "asynchronous steps yes" in capsys.readouterr().out
