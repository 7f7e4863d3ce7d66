"""The recorder on a full disk (ENOSPC): the run stops with a RecorderError (an ObserverError,
never a unit's failure) naming the file, and what was recorded stays a readable CSV of whole
rows. The disk fills at the OS boundary (full_disk.FullDisk: short write, then ENOSPC), in
this process for the master and in a child for the whole `cosim run`."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from full_disk import FullDisk
from mock_units import MockUnit

from cosim.errors import ObserverError, RecorderError, UnitError
from cosim.execution import Execution
from cosim.observers.recorder import CsvRecorder
from cosim.recording import read_csv
from cosim.system import SystemStructure

MS = 1_000_000
ROOT = Path(__file__).resolve().parents[1]


def system() -> SystemStructure:
    s = SystemStructure()
    src = MockUnit("src", outputs={"y": 6}, fn=lambda t, u: {"y": np.sin(t + np.arange(6.0))})
    s.add(src, MS)
    s.add(MockUnit("plant", inputs={"u": 6}, outputs={"q": 6}, feedthrough=False), MS)
    s.connect("src", "y", "plant", "u")
    return s


@pytest.mark.parametrize("free", [0, 150, 20_000, 200_000])
def test_a_full_disk_stops_the_run_with_a_recorder_error_naming_the_file(
    tmp_path, monkeypatch, free
):
    """`free` bytes left: none (not even the header), less than the header, part of the first
    block of rows, several blocks."""
    path = tmp_path / "timeseries.csv"
    disk = FullDisk(free).install(monkeypatch)
    plant = system()
    recorder = CsvRecorder(path, [("src", "y"), ("plant", "q")], MS)
    with pytest.raises(RecorderError) as err:
        Execution(plant, 0, 60_000 * MS, [recorder]).run()
    assert disk.fired
    assert isinstance(err.value, ObserverError) and not isinstance(err.value, UnitError)
    message = str(err.value)
    assert str(path) in message and "disk full" in message and "unit" not in message
    assert all(entry.unit.ended for entry in plant.units.values())
    text = path.read_bytes()
    assert len(text) <= free and (text == b"" or text.endswith(b"\n"))
    if free >= 20_000:  # the header and some rows made it: they read back, in time order
        rec = read_csv(path)
        assert len(rec) == recorder.rows > 0
        assert np.all(np.diff(rec.time) > 0) and rec.time[0] == 0.0
        np.testing.assert_allclose(rec.signal("src.y")[0], np.sin(np.arange(6.0)))


def test_cosim_run_on_a_full_disk_fails_in_one_line_and_keeps_a_readable_csv(tmp_path):
    scenario = tmp_path / "s.yaml"
    scenario.write_text(
        textwrap.dedent(
            """
            name: full
            time: {stop: 60 s, step: 1 ms}
            units:
              ref: {kind: sinusoid, options: {size: 6}, parameters: {omega: 3}}
            """
        )
    )
    out = tmp_path / "out"
    code = textwrap.dedent(
        f"""
        import sys
        sys.path[:0] = [{str(ROOT)!r}, {str(ROOT / "tests")!r}]
        from full_disk import FullDisk
        disk = FullDisk(300_000).install()
        from cosim.cli import main
        code = main(["run", {str(scenario)!r}, "-o", {str(out)!r}, "-q"])
        sys.exit(code if disk.fired else 99)
        """
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 1, proc.stderr  # 99: the recorder did not write through os.write
    line = proc.stderr.strip()
    assert "\n" not in line and "recorder" in line and "disk full" in line, line
    assert "timeseries.csv" in line and "unit" not in line
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "failed" and "recorder" in manifest["error"]
    csv = out / "timeseries.csv"
    assert csv.read_bytes().endswith(b"\n") and csv.stat().st_size <= 300_000
    rec = read_csv(csv)
    assert len(rec) == manifest["rows_recorded"] >= 512  # at least one block of rows
