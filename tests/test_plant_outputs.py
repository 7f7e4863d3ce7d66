"""Derived plant outputs (plant_exudyn.outputs): computed on first read, and the same bytes
whenever and whether they are read.

Three locks on the values:
- `StepOutputs` reads as a dict in every way (item, get, in, iteration order, len, copy,
  ==, pickling), computing each derived port once;
- each plant's outputs of step k, read only after later steps, equal bit for bit an
  independent recomputation at step k from Exudyn's state and the inputs held over the step
  (the formulas of eq. 6.9 and eq. 6.3, written out here);
- a short scenario run recording every plant output gives the same CSV bytes whether the
  outputs are read lazily or all forced at each step (the eager evaluation of before).
"""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest

from afp_cell.poses import matrix_to_euler_zyx
from afp_cell.rss_kinematics import inverse_jacobian
from afp_cell.rss_statics import static_crank_torques
from cosim.execution import Execution
from cosim.observers.recorder import CsvRecorder
from cosim.scenario.apply import plan_scenario
from cosim.time import parse_duration
from plant_exudyn.outputs import StepOutputs
from plant_exudyn.parallel_robot import CRANKS, POSE, STAGE, ParallelRobotUnit
from plant_exudyn.serial_robot import SerialRobotUnit

MS = 1_000_000
ROOT = Path(__file__).resolve().parents[1]


def _outputs(calls: list[str]) -> StepOutputs:
    def derived(name: str, value: float):
        def compute():
            calls.append(name)
            return np.array([value])

        return compute

    return StepOutputs(
        {"a": np.array([1.0]), "c": np.array([3.0])},
        {"b": derived("b", 2.0), "d": derived("d", 4.0)},
        ("a", "b", "c", "d"),
    )


def test_a_derived_port_is_computed_once_on_first_read():
    calls: list[str] = []
    out = _outputs(calls)
    assert calls == [] and "b" in out and "d" in out and "x" not in out and len(out) == 4
    assert out["b"][0] == 2.0 and out["b"] is out["b"] and calls == ["b"]
    assert out.get("d")[0] == 4.0 and out.get("x", "none") == "none" and calls == ["b", "d"]
    with pytest.raises(KeyError):
        out["x"]


@pytest.mark.parametrize(
    "view",
    [list, lambda o: list(o.keys()), lambda o: [k for k, _ in o.items()], lambda o: list(dict(o))],
)
def test_every_view_sees_every_port_in_port_order(view):
    calls: list[str] = []
    assert view(_outputs(calls)) == ["a", "b", "c", "d"]
    assert sorted(calls) == ["b", "d"]


def test_copies_comparisons_and_pickles_are_plain_dicts_of_every_port():
    out = _outputs([])
    plain = {k: np.array([float(i + 1)]) for i, k in enumerate("abcd")}
    for other in (out.copy(), pickle.loads(pickle.dumps(_outputs([]))), {**_outputs([])}):
        assert type(other) is dict and list(other) == list("abcd")
        assert all(np.array_equal(other[k], plain[k]) for k in plain)
    assert [v[0] for v in out.values()] == [1.0, 2.0, 3.0, 4.0]
    assert _outputs([]) == _outputs([])  # arrays of one element compare as scalars


def _serial_expected(unit: SerialRobotUnit, tau: np.ndarray, tau_d: np.ndarray) -> dict:
    """Every output of the M-20iA at its current state, eagerly, from Exudyn's own reads."""
    m = unit.model
    assert m is not None
    mbs, p = m.mbs, m.params
    q = np.array(mbs.systemData.GetODE2Coordinates())
    qd = np.array(mbs.systemData.GetODE2Coordinates_t())
    rot = np.asarray(mbs.GetSensorValues(m.flange_sensor_rot)).reshape(3, 3) @ m.flange_in_link6
    angles = matrix_to_euler_zyx(rot)
    q_min, q_max = np.array(p.q_min), np.array(p.q_max)
    over = np.any(np.abs(q - 0.5 * (q_max + q_min)) > 0.5 * (q_max - q_min))
    over = over or np.any(np.abs(qd) > np.array(p.qd_max))
    k = 0.8  # nominal_scale's start value
    return {
        "q": q,
        "qd": qd,
        "ee_pose": np.concatenate([mbs.GetSensorValues(m.flange_sensor_pos), angles]),
        "roller_pose": np.concatenate([mbs.GetSensorValues(m.roller_sensor_pos), angles]),
        "limit_violation": np.array([1.0 if over else 0.0]),
        "dU_true": (1.0 - k) * (tau - tau_d) + tau_d,  # eq. 6.9 along the motion
    }


def _assert_same_bytes(got: dict, expected: dict) -> None:
    assert list(got) == list(expected)
    for port, value in expected.items():
        assert got[port].dtype == np.float64 and got[port].tobytes() == value.tobytes(), port


def test_serial_outputs_read_late_are_the_bytes_computed_at_their_step():
    unit = SerialRobotUnit("robot")
    unit.setup({}, 0)
    unit.start()
    rng = np.random.default_rng(3)
    kept = []
    for k in range(40):
        tau, tau_d = rng.normal(0.0, 40.0, 6), rng.normal(0.0, 2.0, 6)
        unit.set_inputs({"tau": tau, "tau_d": tau_d})
        unit.do_step(k * MS, MS)
        kept.append((unit.get_outputs(), _serial_expected(unit, tau, tau_d)))
    for got, expected in kept:  # read after every later step
        _assert_same_bytes(got, expected)
    assert any(g["limit_violation"][0] == 0.0 for g, _ in kept)


def test_the_roller_position_is_the_bytes_of_exudyns_own_sensor_over_a_wide_motion():
    """roller_pose's position is computed from link 6's origin and rotation, in the order of
    Exudyn's Position sensor at the roller offset (which the plant no longer calls per step):
    the same bytes at every state of a violent motion (torques of +-150 N m, every joint
    turning, 1.5 s)."""
    unit = SerialRobotUnit("robot")
    unit.setup({}, 0)
    unit.start()
    m = unit.model
    assert m is not None
    rng = np.random.default_rng(11)
    turned = np.zeros(6)
    for k in range(1500):
        if k % 50 == 0:
            tau = rng.uniform(-150.0, 150.0, 6) * np.array([1, 1, 1, 0.05, 0.05, 0.01])
        unit.set_inputs({"tau": tau})
        unit.do_step(k * MS, MS)
        pose = unit.get_outputs()["roller_pose"]
        assert pose[:3].tobytes() == m.mbs.GetSensorValues(m.roller_sensor_pos).tobytes(), k
        turned = np.maximum(turned, np.abs(unit.get_outputs()["q"]))
    assert np.all(turned > 0.05)


def _parallel_expected(unit: ParallelRobotUnit, torques: np.ndarray) -> dict:
    """Every output of the 6-RSS plant at its current state, eagerly; dU_true by eq. 6.3."""
    model = unit.model
    assert model is not None
    reference = model.stage_reference
    q, qd, mandrel = model.read()
    model.stage_reference = reference  # read() moved the unwrap reference: put it back
    j_inv = inverse_jacobian(unit.geometry, q[POSE], q[CRANKS])
    return {
        "theta": q[CRANKS],
        "theta_dot": qd[CRANKS],
        "pose": q[POSE],
        "pose_dot": qd[POSE],
        "stage": q[STAGE : STAGE + 1],
        "mandrel_pose": mandrel,
        "dU_true": (1.0 - 0.8) * (j_inv.T @ torques),
    }


def test_parallel_outputs_read_late_are_the_bytes_computed_at_their_step():
    unit = ParallelRobotUnit("robot", input_mode="torque")
    unit.setup({}, 0)
    hold = static_crank_torques(unit.geometry, unit.mandrel, unit.pose0, 0.0)
    rng = np.random.default_rng(5)
    unit.set_inputs({"tau": hold, "stage_d": np.array([0.0])})
    unit.start()
    kept = []
    for k in range(40):
        tau = hold + rng.normal(0.0, 5.0, 6)
        unit.set_inputs({"tau": tau, "stage_d": np.array([0.01 * k])})
        unit.do_step(k * MS, MS)
        kept.append((unit.get_outputs(), _parallel_expected(unit, tau)))
    for got, expected in kept:
        _assert_same_bytes(got, expected)
    assert len({g["dU_true"].tobytes() for g, _ in kept}) == len(kept)


def _recorded_bytes(path: Path, unit: str, eager: bool, tmp: Path) -> bytes:
    """CSV of 0.3 s of the scenario, recording every output of `unit` as well; `eager` forces
    every output at each step, as the plants did before outputs were derived on read."""
    plan = plan_scenario(path)
    if plan.variants:
        plan = next(iter(plan.variants.values()))
    entry = plan.system.units[unit]
    record = list(plan.record)
    record += [(unit, p.name) for p in entry.description.outputs if (unit, p.name) not in record]
    if eager:
        original = entry.unit.get_outputs

        def forced():
            out = original()
            out.copy()  # computes every derived port now
            return out

        entry.unit.get_outputs = forced  # type: ignore[method-assign]
    csv = tmp / f"{path.stem}-{eager}.csv"
    recorder = CsvRecorder(csv, record, plan.record_period_ns)
    start = plan.scenario.time.start
    Execution(plan.system, start, start + parse_duration("0.3 s"), [recorder]).run()
    return csv.read_bytes()


@pytest.mark.parametrize(
    ("scenario", "unit"), [("serial_smc.yaml", "robot"), ("drnn_parallel.yaml", "robot")]
)
def test_a_run_records_the_same_bytes_read_lazily_or_all_at_once(scenario, unit, tmp_path):
    path = ROOT / "scenarios" / scenario
    lazy = _recorded_bytes(path, unit, False, tmp_path)
    assert lazy == _recorded_bytes(path, unit, True, tmp_path)
    assert lazy.count(b"\n") > 10 and b"dU_true" in lazy.split(b"\n")[0]
