"""The block recorder: the same bytes as the row-by-row writer for every shipped scenario,
typed columns written exactly, the C row formatter identical to Python's repr(), and a
crash that leaves whole blocks."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from recorder_reference import RowByRowCsv

from cosim.execution import Execution
from cosim.observers import csvtext
from cosim.observers.recorder import BLOCK_ROWS, CsvRecorder, NpyRecorder
from cosim.recording import NpyFormatError, read_csv, read_recording
from cosim.run import run_plan
from cosim.scenario.apply import plan_scenario
from cosim.system import SystemStructure
from cosim.time import parse_duration
from cosim.unit import Port, Unit, UnitDescription

MS = 1_000_000
ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = sorted((ROOT / "scenarios").glob("*.yaml"))


def _plans():
    for path in SCENARIOS:
        plan = plan_scenario(path)
        if plan.variants:
            for name in plan.variants:
                yield pytest.param(path, name, id=f"{path.stem}[{name}]")
        else:
            yield pytest.param(path, None, id=path.stem)


@pytest.mark.parametrize(("path", "variant"), list(_plans()))
def test_every_scenario_records_the_bytes_of_the_row_by_row_writer(path, variant, tmp_path):
    """Both writers observe the same run, across block boundaries (blocks of 64 rows here)
    and the stop instant."""
    plan = plan_scenario(path)
    if variant is not None:
        plan = plan.variants[variant]
    stop = plan.scenario.time.start + min(150 * plan.record_period_ns, parse_duration("0.5 s"))
    new = CsvRecorder(tmp_path / "new.csv", plan.record, plan.record_period_ns, block_rows=64)
    old = RowByRowCsv(tmp_path / "old.csv", plan.record, plan.record_period_ns)
    Execution(plan.system, plan.scenario.time.start, stop, [new, old]).run()
    data = (tmp_path / "new.csv").read_bytes()
    assert data == (tmp_path / "old.csv").read_bytes()
    assert new.rows == data.count(b"\n") - 1 > 1


def _values(rng: np.random.Generator, n: int) -> np.ndarray:
    """Doubles of every sort: noise at all scales, short decimals, powers of two and ten and
    their neighbours, integers, random bit patterns (subnormals, inf, nan)."""
    tens = 10.0 ** rng.integers(-20, 22, n)
    parts = [
        rng.normal(size=n),
        rng.normal(size=n) * tens,
        rng.integers(0, 2**64 - 1, n, dtype=np.uint64).view(np.float64),
        np.round(rng.normal(size=n) * 1e4) / 10.0 ** rng.integers(0, 12, n),
        2.0 ** rng.integers(-1074, 1024, n),
        tens,
        np.nextafter(tens, np.inf),
        np.nextafter(tens, 0),
        rng.integers(-(2**53), 2**53, n).astype(np.float64),
        np.array([0.0, -0.0, 1e-14, 2.0**53, 2.0**53 - 1, 5e-324, 1.7976931348623157e308, 0.1]),
    ]
    return np.concatenate(parts)


def test_the_c_formatter_writes_what_repr_writes():
    lib = csvtext.load_kernel()
    if lib is None:
        pytest.skip("no C compiler: the Python formatter is the only one")
    x = _values(np.random.default_rng(7), 20_000).reshape(-1, 1)
    fmt = csvtext.RowFormatter(x.shape[0], 1, native=True)
    got = fmt.format([("float", x)], x.shape[0]).decode("ascii").split("\n")[:-1]
    want = [repr(v) for v in x[:, 0].tolist()]
    assert [(w, g) for w, g in zip(want, got, strict=True) if w != g] == []


def test_native_and_python_formatters_agree_on_every_kind():
    rng = np.random.default_rng(3)
    n = 300
    cols = [
        ("time", rng.integers(-(10**15), 10**15, (n, 1))),
        ("float", _values(rng, n)[: 4 * n].reshape(n, 4)),
        ("int", rng.integers(-(2**63), 2**63 - 1, (n, 3), dtype=np.int64)),
        ("uint", rng.integers(0, 2**64 - 1, (n, 2), dtype=np.uint64)),
        ("bool", rng.integers(0, 2, (n, 2)).astype(bool)),
    ]
    python = csvtext.format_rows_python(cols)
    assert python.count(b"\n") == n
    native = csvtext.RowFormatter(n, 12, native=None)
    assert native.format(cols, n) == python
    fallback = csvtext.RowFormatter(n, 12, native=False)
    assert fallback.format(cols, n) == python


class Typed(Unit):
    """Outputs of four element types: y float64, i int64, u uint8, b bool (functions of k)."""

    def __init__(self, name):
        super().__init__(name)
        self.k = 0

    def describe(self):
        return UnitDescription(
            outputs=(
                Port("y", 2),
                Port("i", 2, dtype="int64"),
                Port("u", 1, dtype="uint8"),
                Port("b", 1, dtype="bool"),
            )
        )

    def setup(self, parameters, start_ns):
        self.k = 0

    def set_inputs(self, values):
        pass

    def do_step(self, t_ns, dt_ns):
        self.k += 1

    def get_outputs(self):
        k = self.k
        return {
            "y": np.array([k / 3.0, -k * 1e-20]),
            "i": np.array([2**62 + k, -k], dtype=np.int64),
            "u": np.array([k % 256], dtype=np.uint8),
            "b": np.array([k % 2 == 1]),
        }


def test_typed_ports_are_written_exactly(tmp_path):
    system = SystemStructure()
    system.add(Typed("x"), MS)
    path = tmp_path / "t.csv"
    signals = [("x", "y"), ("x", "i"), ("x", "u"), ("x", "b")]
    Execution(system, 0, 700 * MS, [CsvRecorder(path, signals, MS)]).run()
    lines = path.read_text().split("\n")
    assert lines[0] == "time,x.y[1],x.y[2],x.i[1],x.i[2],x.u,x.b"
    k = 1  # a feedthrough unit: the row at t holds its outputs after its step at t
    assert lines[1] == f"0,{1 / 3.0!r},-1e-20,{2**62 + 1},-1,1,1"
    k = 301
    assert lines[k] == f"0.3,{k / 3.0!r},{-k * 1e-20!r},{2**62 + k},{-k},{k % 256},1"
    assert lines[k + 1].endswith(f",{2**62 + k + 1},{-k - 1},{(k + 1) % 256},0")
    rec = read_csv(path)
    assert len(rec) == 701 and rec.signal("x.b")[:, 0].tolist()[:4] == [1.0, 0.0, 1.0, 0.0]
    assert rec.signal("x.i")[300, 1] == -301.0


def _killed_run(path: Path, recorder: str) -> None:
    """A run recording into `path` with `recorder` (a class of cosim.observers.recorder),
    killed with SIGKILL at 1.3 s of a 5 s run."""
    code = textwrap.dedent(
        f"""
        import os, signal, sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from test_recorder_blocks import Typed
        from cosim.execution import Execution
        from cosim.observers.recorder import {recorder} as Recorder
        from cosim.system import SystemStructure
        system = SystemStructure()
        system.add(Typed("x"), 1_000_000)
        kill = lambda t: t == 1300 * 1_000_000 and os.kill(os.getpid(), signal.SIGKILL)
        rec = Recorder({str(path)!r}, [("x", "y"), ("x", "i")], 1_000_000)
        Execution(system, 0, 5_000_000_000, [rec], on_instant=kill).run()
        """
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == -signal.SIGKILL, proc.stderr


def test_a_killed_run_leaves_whole_blocks(tmp_path):
    """SIGKILL in the middle of a run: the file holds the header and whole rows, all but the
    rows of the block being filled."""
    path = tmp_path / "k.csv"
    _killed_run(path, "CsvRecorder")
    text = path.read_text()
    assert text.endswith("\n")
    rows = text.count("\n") - 1
    assert 1300 - BLOCK_ROWS <= rows <= 1300  # at most the block being filled is lost
    assert len(read_csv(path)) == rows and os.path.getsize(path) == len(text)


def test_npy_and_csv_read_back_identically_and_keep_types(tmp_path):
    """One run, both formats: the same Recording bit for bit; the .npy keeps each port's
    dtype and loads with plain np.load."""
    system = SystemStructure()
    system.add(Typed("x"), MS)
    signals = [("x", "y"), ("x", "i"), ("x", "u"), ("x", "b")]
    csv, npy = tmp_path / "t.csv", tmp_path / "t.npy"
    recorders = [CsvRecorder(csv, signals, MS, block_rows=64), NpyRecorder(npy, signals, MS, 64)]
    Execution(system, 0, 700 * MS, recorders).run()
    a, b = read_csv(csv), read_recording(npy)
    assert a.names == b.names and np.array_equal(a.time, b.time)
    for name in a.names:
        assert np.array_equal(a.signal(name), b.signal(name)), name
    table = np.load(npy)
    assert table.shape == (701,) and table["time_ns"][300] == 300 * MS
    assert table["x.i"].dtype == np.int64 and table["x.i"][300, 0] == 2**62 + 301
    assert table["x.u"].dtype == np.uint8 and table["x.b"].dtype == np.bool_


def test_a_scenario_runs_into_npy_with_the_same_metrics(tmp_path):
    plan = plan_scenario(ROOT / "scenarios" / "serial_smc.yaml")
    stop = parse_duration("1.2 s")
    a = run_plan(plan, tmp_path / "csv", progress=False, stop_ns=stop)
    plan = plan_scenario(ROOT / "scenarios" / "serial_smc.yaml")
    b = run_plan(plan, tmp_path / "npy", progress=False, stop_ns=stop, fmt="npy")
    assert a.csv.name == "timeseries.csv" and b.csv.name == "timeseries.npy"
    assert a.metrics == b.metrics and a.metrics
    md = [(tmp_path / f / "metrics.md").read_text() for f in ("csv", "npy")]
    assert md[0] == md[1]


def test_a_killed_npy_run_reads_back_its_whole_blocks(tmp_path):
    path = tmp_path / "k.npy"
    _killed_run(path, "NpyRecorder")
    rec = read_recording(path)
    assert 1300 - BLOCK_ROWS <= len(rec) <= 1300
    assert rec.time.tolist() == [k / 1000 for k in range(len(rec))]
    assert np.load(path).shape == (len(rec),)  # the header counts the rows written


def test_a_file_that_is_not_a_recording_is_refused(tmp_path):
    bad = tmp_path / "x.npy"
    np.save(bad, np.zeros(3))
    with pytest.raises(NpyFormatError, match="not a recording"):
        read_recording(bad)
    bad.write_bytes(b"time,a\n0,1\n")
    with pytest.raises(NpyFormatError, match="not a .npy file"):
        read_recording(bad)


class Texts(Typed):
    """Typed's outputs plus a text port (an FMI String output)."""

    def describe(self):
        base = super().describe()
        return UnitDescription(outputs=(*base.outputs, Port("label", 1, dtype="str")))


def test_text_ports_are_recorded_as_csv_and_refused_by_npy():
    from cosim.scenario.apply import _record_signals
    from cosim.scenario.schema import RecordConfig, Scenario
    from cosim.scenario.strict import Problems

    system = SystemStructure()
    system.add(Texts("x"), MS)
    problems = Problems("s.yaml")
    chosen = _record_signals(Scenario(), system, problems)
    assert chosen == [("x", "y"), ("x", "i"), ("x", "u"), ("x", "b"), ("x", "label")]
    assert not problems
    asked = Scenario(record=RecordConfig(signals=["x.y", "x.label"], format="npy"))
    assert _record_signals(asked, system, problems) == [("x", "y")]
    assert [p.path for p in problems] == ["record.signals[1]"] and "str values" in str(problems[0])
