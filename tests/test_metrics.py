"""Recording reader, metrics and tables, checked against closed forms and hand-written files."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from cosim.analysis_specs import MetricSpec
from cosim.metrics import compute_metrics
from cosim.recording import Recording, UnknownSignalError, column_names, read_csv, write_csv
from cosim.report import write_metrics
from cosim.tables import comparison_table, format_number, metrics_markdown, rank_runs
from cosim.time import NS_PER_S as S


def uniform_time(n: int, dt_ns: int = 1_000_000) -> np.ndarray:
    """Recorded instants as the master produces them: integer nanoseconds, then seconds."""
    return np.arange(n, dtype=np.int64) * dt_ns / 1e9


def table_rows(markdown: str) -> list[list[str]]:
    """The body rows of the markdown tables in a text, cells stripped."""
    rows = []
    for line in markdown.splitlines():
        if line.startswith("|") and not line.startswith("|---"):
            rows.append([c.strip() for c in line.strip("|").split("|")])
    return rows


# ---------------------------------------------------------------- recording and CSV


def test_column_names_expand_vectors_with_one_based_indices():
    assert column_names("robot.q", 3) == ["robot.q[1]", "robot.q[2]", "robot.q[3]"]
    assert column_names("sensor.trigger", 1) == ["sensor.trigger"]
    with pytest.raises(ValueError):
        column_names("robot.q", 0)


def write_rows(path, header, rows, tail=""):
    with path.open("w", newline="") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(header)
        writer.writerows([[repr(float(v)) for v in row] for row in rows])
        f.write(tail)


def test_read_csv_round_trip_of_a_hand_written_file(tmp_path):
    rng = np.random.default_rng(1)
    t = uniform_time(50)
    q, flag = rng.normal(size=(50, 6)), rng.integers(0, 2, size=(50, 1)).astype(float)
    header = ["time", *column_names("robot.q", 6), *column_names("monitor.trigger", 1)]
    write_rows(tmp_path / "run.csv", header, np.column_stack([t, q, flag]))
    rec = read_csv(tmp_path / "run.csv")
    assert rec.names == ["robot.q", "monitor.trigger"]
    np.testing.assert_array_equal(rec.time, t)
    np.testing.assert_array_equal(rec.signal("robot.q"), q)
    np.testing.assert_array_equal(rec.signal("monitor.trigger"), flag)


def test_write_csv_then_read_csv_is_exact(tmp_path):
    rng = np.random.default_rng(2)
    rec = Recording(uniform_time(20), {"a.x": rng.normal(size=(20, 2)), "b.y": rng.normal(size=20)})
    back = read_csv(write_csv(rec, tmp_path / "r.csv"))
    np.testing.assert_array_equal(back.time, rec.time)
    for name in rec.names:
        np.testing.assert_array_equal(back.signal(name), rec.signal(name))


@pytest.mark.parametrize("tail", ["0.005,1.5,2", "0.005,1.5,2.25", "0.00"])
def test_truncated_last_line_is_dropped(tmp_path, tail):
    rows = np.column_stack([uniform_time(5), np.arange(5.0), -np.arange(5.0)])
    write_rows(tmp_path / "partial.csv", ["time", "u.a", "u.b"], rows, tail=tail)
    rec = read_csv(tmp_path / "partial.csv")
    assert len(rec) == 5  # the unterminated line is incomplete even if it has every field
    np.testing.assert_array_equal(rec.signal("u.a")[:, 0], np.arange(5.0))


def test_header_must_start_with_time(tmp_path):
    write_rows(tmp_path / "bad.csv", ["t", "u.a"], [[0.0, 1.0]])
    with pytest.raises(ValueError, match="time"):
        read_csv(tmp_path / "bad.csv")


def test_malformed_complete_line_is_an_error_naming_the_line(tmp_path):
    (tmp_path / "bad.csv").write_text("time,u.a\n0,1\n0.001,1,2\n0.002,3\n")
    with pytest.raises(ValueError, match="line 3"):
        read_csv(tmp_path / "bad.csv")


def test_vector_indices_must_run_from_one(tmp_path):
    (tmp_path / "bad.csv").write_text("time,u.q[2],u.q[3]\n0,1,2\n")
    with pytest.raises(ValueError, match=r"\[1\]"):
        read_csv(tmp_path / "bad.csv")


def test_unknown_signal_lists_the_known_names():
    rec = Recording(uniform_time(3), {"robot.q": np.zeros((3, 6))})
    with pytest.raises(UnknownSignalError, match="robot.q"):
        rec.signal("robot.qd")
    assert not isinstance(UnknownSignalError("x"), KeyError)  # a user's typo, not a bug


def test_window_selects_exactly_the_rows_in_the_closed_interval():
    rec = Recording(uniform_time(1001), {"u.e": uniform_time(1001)})
    w = rec.window(0.25, 0.5)
    assert len(w) == 251 and w.time[0] == 0.25 and w.time[-1] == 0.5
    assert len(rec.window(0.2505, 0.5)) == 250  # between samples: the next one is first
    assert len(rec.window(0.9)) == 101  # to the end
    # 0.1 + 0.2 != 0.3 in floating point, yet it is the same nanosecond instant
    near = Recording(np.array([0.1 + 0.2, 0.4]), {"u.e": np.zeros(2)})
    assert len(near.window(0.3, 0.3)) == 1


# ---------------------------------------------------------------- metrics, closed forms


def sinusoid_recording(amplitude: float, periods: int, per_period: int) -> Recording:
    """A sin(w t) sampled uniformly over whole periods (last sample one step before the end)."""
    n = periods * per_period
    t = uniform_time(n)
    w = 2.0 * math.pi / (per_period * 1e-3)
    return Recording(t, {"ref.y": amplitude * np.sin(w * t), "plant.y": np.zeros(n)})


def test_sinusoid_rms_mae_mean_std_match_closed_forms():
    amplitude, per_period = 0.7, 1000
    rec = sinusoid_recording(amplitude, periods=3, per_period=per_period)
    stats = ("mae", "rmse", "rms", "max_abs", "mean", "std")
    m = compute_metrics(rec, [MetricSpec("s", "ref.y", stats=stats)])["s"]
    c = m["components"]["1"]
    # Over whole periods, (1/N) sum sin^2 = 1/2 exactly for N > 2 uniform samples.
    assert c["rms"] == pytest.approx(amplitude / math.sqrt(2), rel=1e-12)
    assert c["rmse"] == c["rms"]
    assert c["std"] == pytest.approx(amplitude / math.sqrt(2), rel=1e-12)
    assert abs(c["mean"]) < 1e-12
    # Discrete mean of |sin| over n samples per half period: (1/n) cot(pi / (2 n)) -> 2/pi.
    n_half = per_period // 2
    exact_discrete = amplitude / n_half / math.tan(math.pi / (2 * n_half))
    assert c["mae"] == pytest.approx(exact_discrete, rel=1e-12)
    assert c["mae"] == pytest.approx(2 * amplitude / math.pi, rel=1e-5)
    assert c["max_abs"] == pytest.approx(amplitude, rel=1e-12)
    assert m["samples"] == 3 * per_period


def test_constant_offset():
    n = 200
    rec = Recording(uniform_time(n), {"u.e": np.full((n, 2), [-0.3, 0.5])})
    stats = ("mae", "rmse", "mean", "std", "max_abs")
    c = compute_metrics(rec, [MetricSpec("o", "u.e", stats=stats)])["o"]["components"]
    for label, offset in (("1", -0.3), ("2", 0.5)):
        size = abs(offset)
        expected = {"mae": size, "rmse": size, "mean": offset, "std": 0, "max_abs": size}
        assert c[label] == pytest.approx(expected, abs=1e-15)


def test_signal_minus_is_the_error_of_two_sinusoids():
    n, w = 4000, 2 * math.pi / 1.0  # four whole periods of 1 s at 1 ms
    t = uniform_time(n)
    rec = Recording(t, {"ref.q_d": 0.9 * np.sin(w * t), "robot.q": 0.6 * np.sin(w * t)})
    m = compute_metrics(rec, [MetricSpec("e", "ref.q_d", minus="robot.q", stats=("rmse",))])
    assert m["e"]["components"]["1"]["rmse"] == pytest.approx(0.3 / math.sqrt(2), rel=1e-12)
    assert m["e"]["minus"] == "robot.q"


def test_window_metric_uses_only_the_window_rows_and_reports_it():
    t = uniform_time(1001)
    rec = Recording(t, {"u.e": t.copy()})  # e = t: mean over [a, b] is (a + b) / 2 exactly
    spec = MetricSpec("w", "u.e", window=(S // 4, S // 2), stats=("mean", "max_abs"))
    m = compute_metrics(rec, [spec])["w"]
    assert m["samples"] == 251 and m["window"] == [0.25, 0.5]
    assert m["components"]["1"]["mean"] == pytest.approx(0.375, rel=1e-12)
    assert m["components"]["1"]["max_abs"] == 0.5
    to_end = compute_metrics(rec, [MetricSpec("w", "u.e", window=(9 * S // 10,))])["w"]
    assert to_end["window"] == [0.9, 1.0] and to_end["samples"] == 101


def test_wrap_angles_across_pi():
    n = 100
    ref = np.tile([math.pi - 0.01, 0.2], (n, 1))
    actual = np.tile([-math.pi + 0.01, 0.1], (n, 1))  # = pi + 0.01, wrapped by the sensor
    rec = Recording(uniform_time(n), {"ref.x": ref, "sensor.x": actual})
    wrapped = MetricSpec("a", "ref.x", minus="sensor.x", wrap_angles=(0,), stats=("mean",))
    raw = MetricSpec("b", "ref.x", minus="sensor.x", stats=("mean",))
    m = compute_metrics(rec, [wrapped, raw])
    assert m["a"]["components"]["1"]["mean"] == pytest.approx(-0.02, abs=1e-12)
    assert m["b"]["components"]["1"]["mean"] == pytest.approx(2 * math.pi - 0.02, abs=1e-12)
    assert m["a"]["components"]["2"]["mean"] == pytest.approx(0.1, abs=1e-12)  # not wrapped


def test_scale_unit_labels_and_per_component_units():
    n = 50
    err = np.tile([0.002, -0.004, 0.0015], (n, 1))  # m, m, rad
    rec = Recording(uniform_time(n), {"u.e": err})
    one = MetricSpec("p", "u.e", components=(0, 1), scale=1e3, unit="mm", labels=("X", "Y"))
    mixed = MetricSpec(
        "pose", "u.e", scales=(1e3, 1e3, 1e3), units=("mm", "mm", "1e-3 rad"),
        labels=("X position", "Y position", "X orientation"), stats=("mae",),
    )  # fmt: skip
    m = compute_metrics(rec, [one, mixed])
    assert m["p"]["unit"] == "mm" and list(m["p"]["components"]) == ["X", "Y"]
    assert m["p"]["components"]["Y"]["mae"] == pytest.approx(4.0)
    assert m["pose"]["unit"] == ""  # mixed: see per-component units
    assert m["pose"]["units"]["X orientation"] == "1e-3 rad"
    assert m["pose"]["components"]["X orientation"]["mae"] == pytest.approx(1.5)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (MetricSpec("m", "robot.qd"), "unknown signal 'robot.qd'.*robot.q"),
        (MetricSpec("m", "robot.q", minus="ref.x"), "size mismatch"),
        (MetricSpec("m", "robot.q", window=(5 * S,)), "no samples"),
        (MetricSpec("m", "robot.q", stats=("median",)), "unknown stats"),
        (MetricSpec("m", "robot.q", labels=("a",)), "labels"),
        (MetricSpec("m", "robot.q", wrap_angles=(6,)), "wrap_angles"),
    ],
)
def test_bad_specs_raise_value_error(spec, message):
    rec = Recording(uniform_time(10), {"robot.q": np.zeros((10, 6)), "ref.x": np.zeros((10, 3))})
    with pytest.raises(ValueError, match=message):
        compute_metrics(rec, [spec])


def test_diverged_run_gives_null_not_nan():
    e = np.array([0.0, 1.0, np.nan])
    m = compute_metrics(Recording(uniform_time(3), {"u.e": e}), [MetricSpec("d", "u.e")])
    assert m["d"]["components"]["1"] == {"mae": None, "rmse": None}
    json.dumps(m, allow_nan=False)


def test_markdown_shows_the_json_numbers(tmp_path):
    rng = np.random.default_rng(3)
    labels = tuple(f"Joint {i}" for i in range(1, 7))
    rec = Recording(uniform_time(500), {"ref.q_d": rng.normal(size=(500, 6)) * 1e-3,
                                        "robot.q": np.zeros((500, 6))})  # fmt: skip
    spec = MetricSpec("joint_tracking", "ref.q_d", "robot.q", scale=1e3, unit="1e-3 rad",
                      labels=labels, stats=("mae", "rmse", "max_abs"))  # fmt: skip
    metrics = compute_metrics(rec, [spec])
    json_path, md_path = write_metrics(tmp_path, metrics, "Serial robot")
    assert json.loads(json_path.read_text()) == metrics
    md = md_path.read_text()
    assert md == metrics_markdown(metrics, "Serial robot") and md.startswith("# Serial robot")
    rows = table_rows(md)
    assert rows[0] == ["Component (1e-3 rad)", "MAE", "RMSE", "Max abs"]
    for row, label in zip(rows[1:], labels, strict=True):
        values = metrics["joint_tracking"]["components"][label]
        assert row == [label] + [format_number(values[s]) for s in ("mae", "rmse", "max_abs")]
        assert float(row[1]) == pytest.approx(values["mae"], rel=1e-3)


# ---------------------------------------------------------------- comparison tables


def run_metrics(mae_rmse: dict[str, tuple[float, float]], unit: str = "mm") -> dict:
    components = {k: {"mae": a, "rmse": b} for k, (a, b) in mae_rmse.items()}
    return {"pose": {"signal": "ref.x", "minus": "robot.x", "window": [0.0, 1.0], "unit": unit,
                     "units": dict.fromkeys(components, unit), "samples": 10,
                     "stats": ["mae", "rmse"], "components": components}}  # fmt: skip


def test_comparison_table_layout_follows_thesis_tables():
    runs = {
        "DRNN-ASMC": run_metrics({"X": (0.25, 0.29), "Y": (0.31, 0.33)}),
        "SMC": run_metrics({"X": (0.43, 0.48), "Y": (0.5, 0.55)}),
        "RNN-ASMC": run_metrics({"X": (0.33, 0.37), "Y": (0.41, 0.45)}),
    }
    rows = table_rows(comparison_table(runs, "pose", title="Parallel robot"))
    assert rows[0] == ["Component (mm)", "Index", "DRNN-ASMC", "SMC", "RNN-ASMC"]
    assert [r[:2] for r in rows[1:]] == [["X", "MAE"], ["X", "RMSE"], ["Y", "MAE"], ["Y", "RMSE"]]
    for row in rows[1:]:
        for run, cell in zip(runs, row[2:], strict=True):
            stat = row[1].lower()
            assert cell == format_number(runs[run]["pose"]["components"][row[0]][stat])
    assert rank_runs(runs, "pose") == ["DRNN-ASMC", "RNN-ASMC", "SMC"]


def test_comparison_table_missing_run_and_unit_mismatch():
    runs = {"A": run_metrics({"X": (1.0, 2.0)}), "B": {}}
    rows = table_rows(comparison_table(runs, "pose", stats=("rmse",)))
    assert rows[1] == ["X", "RMSE", "2", "n/a"]
    with pytest.raises(ValueError, match="no run has metric"):
        comparison_table(runs, "joints")
    mixed = {"A": run_metrics({"X": (1.0, 2.0)}), "B": run_metrics({"X": (1.0, 2.0)}, unit="m")}
    with pytest.raises(ValueError, match="reports in"):
        comparison_table(mixed, "pose")
