"""A run always ends in a final state, in a fresh folder, and writes only where it should:
signals, a kill, a full file, a second run into the same folder, pre-placed links."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from cosim.errors import AnalysisError, RecorderError, ResultsError, ScenarioError
from cosim.execution import Execution
from cosim.observers.recorder import CsvRecorder
from cosim.recording import read_csv
from cosim.results_folder import ResultsFolder
from cosim.run import run_plan
from cosim.scenario.apply import plan_scenario
from cosim.system import SystemStructure
from tests.mock_units import MockUnit

MS = 1_000_000
SCENARIO = """
name: state
time: {stop: STOP, step: 1 ms}
units:
  ref: {kind: sinusoid, options: {size: 6}, parameters: {omega: 3}}
"""


def scenario(tmp_path: Path, stop: str = "20 ms", extra: str = "") -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO.replace("STOP", stop) + textwrap.dedent(extra))
    return path


def manifest(folder: Path) -> dict:
    return json.loads((folder / "manifest.json").read_text())


def start_long_run(tmp_path: Path, out: Path) -> subprocess.Popen:
    """`cosim run` paced to the wall clock (an hour of simulated time), once it is recording."""
    path = scenario(tmp_path, "3600 s")
    cmd = [sys.executable, "-m", "cosim.cli", "run", str(path), "-o", str(out), "-q"]
    proc = subprocess.Popen([*cmd, "--realtime"], stderr=subprocess.PIPE, text=True)
    csv = out.with_name(out.name + ".partial") / "timeseries.csv"
    while proc.poll() is None and not (csv.exists() and csv.stat().st_size > 2000):
        time.sleep(0.05)
    assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
    return proc


@pytest.mark.parametrize(
    ("sig", "name", "code"),
    [(signal.SIGTERM, "SIGTERM", 143), (signal.SIGINT, "SIGINT", 130)],
)
def test_a_signal_ends_the_run_in_a_final_state_and_keeps_the_previous_result(
    tmp_path, sig, name, code
):
    out = tmp_path / "out"
    run_plan(plan_scenario(scenario(tmp_path)), out, progress=False)
    assert manifest(out)["status"] == "completed"
    proc = start_long_run(tmp_path, out)
    proc.send_signal(sig)
    _, err = proc.communicate()
    assert proc.returncode == code
    assert err.strip().splitlines()[-1].startswith(f"interrupted by {name}")
    m = manifest(out)  # `terminated` is kept for a model asking to stop (tests/test_early_stop)
    assert (m["status"], m["signal"]) == ("interrupted", name)
    text = (out / "timeseries.csv").read_text()
    assert text.endswith("\n") and len(read_csv(out / "timeseries.csv")) > 10
    assert manifest(out.with_name("out.prev"))["status"] == "completed"  # the previous result


def test_a_killed_run_is_reported_as_killed_by_the_next_run(tmp_path, capsys):
    out = tmp_path / "out"
    proc = start_long_run(tmp_path, out)
    proc.send_signal(signal.SIGKILL)
    proc.communicate()
    partial = tmp_path / "out.partial"
    assert manifest(partial)["status"] == "running"  # nobody could say otherwise
    run_plan(plan_scenario(scenario(tmp_path)), out, progress=False, note=print)
    assert "was killed" in capsys.readouterr().out
    killed = tmp_path / "out.killed"
    assert manifest(killed)["status"] == "killed"
    assert (killed / "timeseries.csv").read_text().endswith("\n")  # whole rows only
    assert manifest(out)["status"] == "completed" and not partial.exists()


def test_a_second_run_into_a_busy_folder_is_refused(tmp_path):
    out = tmp_path / "out"
    plan = plan_scenario(scenario(tmp_path))
    with ResultsFolder(out), pytest.raises(ResultsError, match="in use by another run"):
        run_plan(plan, out, progress=False)
    run_plan(plan, out, progress=False)  # the lock went with its holder
    assert manifest(out)["status"] == "completed"


def test_a_reused_folder_shows_only_the_new_run(tmp_path):
    extra = """
    metrics:
      late: {signal: ref.y, window: [10 ms]}
    plots:
      late_plot: {signals: [ref.y], window: [10 ms]}
    """
    out = tmp_path / "out"
    run_plan(plan_scenario(scenario(tmp_path, "20 ms", extra)), out, progress=False)
    assert {"metrics.json", "late_plot.png"} <= set(os.listdir(out))
    run_plan(plan_scenario(scenario(tmp_path, "20 ms", extra)), out, False, 5 * MS, note=print)
    assert not {"metrics.json", "metrics.md", "late_plot.png"} & set(os.listdir(out))
    assert manifest(out)["outputs"] == ["timeseries.csv"]


def test_results_never_follow_a_pre_placed_link(tmp_path):
    target = tmp_path / "precious"
    target.mkdir()
    (tmp_path / "out").symlink_to(target)
    with pytest.raises(ResultsError, match="symbolic link"):
        run_plan(plan_scenario(scenario(tmp_path)), tmp_path / "out", progress=False)
    assert list(target.iterdir()) == []
    victim = tmp_path / "victim.txt"
    victim.write_text("keep")
    link = tmp_path / "ts.csv"
    link.symlink_to(victim)
    system = SystemStructure()
    system.add(MockUnit("u"), MS)
    with pytest.raises(RecorderError, match="cannot create"):
        Execution(system, 0, 5 * MS, [CsvRecorder(link, [("u", "y")], MS)]).run()
    assert victim.read_text() == "keep"


@pytest.mark.parametrize("name", ["../../x", "..", "/abs/x", ".hidden"])
def test_a_plot_name_cannot_escape_the_results_folder(tmp_path, name):
    extra = f"""
    plots:
      {json.dumps(name)}: {{signals: [ref.y]}}
    """
    with pytest.raises(ScenarioError) as err:
        run_plan(plan_scenario(scenario(tmp_path, "5 ms", extra)), tmp_path / "o", False)
    assert f"plots.{name}" in str(err.value) and not (tmp_path / "o").exists()


def test_an_analysis_failure_after_a_good_run_is_in_the_manifest(tmp_path):
    extra = """
    metrics:
      gap: {signal: ref.y, window: [1.2 ms, 1.6 ms]}
    """
    out = tmp_path / "out"
    with pytest.raises(AnalysisError, match="no samples"):
        run_plan(plan_scenario(scenario(tmp_path, "5 ms", extra)), out, progress=False)
    m = manifest(out)
    assert m["status"] == "failed" and m["analysis"]["status"] == "failed"
    assert m["rows_recorded"] == 6


def test_a_full_file_stops_the_run_blaming_the_recorder(tmp_path):
    """RLIMIT_FSIZE (file size limit) in a child: one line naming the recorder, exit 1, a
    failed manifest and a CSV of whole rows."""
    path = scenario(tmp_path, "60 s")
    out = tmp_path / "out"
    code = textwrap.dedent(
        f"""
        import resource, signal, sys
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (200_000, 200_000))
        from cosim.cli import main
        sys.exit(main(["run", {str(path)!r}, "-o", {str(out)!r}, "-q"]))
        """
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 1, proc.stderr
    line = proc.stderr.strip()
    assert "\n" not in line and "recorder" in line and "file size limit" in line
    assert "unit" not in line
    m = manifest(out)
    assert m["status"] == "failed" and "recorder" in m["error"]
    text = (out / "timeseries.csv").read_text()
    assert text.endswith("\n") and len(read_csv(out / "timeseries.csv")) == m["rows_recorded"]


def test_a_csv_of_time_only_reads_back(tmp_path):
    system = SystemStructure()
    system.add(MockUnit("u"), MS)
    path = tmp_path / "t.csv"
    Execution(system, 0, 3 * MS, [CsvRecorder(path, [], MS)]).run()
    rec = read_csv(path)
    assert rec.time.tolist() == [0.0, 0.001, 0.002, 0.003] and rec.names == []


@pytest.mark.parametrize("folder", [".", "..", "x/.."])
def test_the_results_folder_is_never_the_working_directory_or_its_parent(tmp_path, folder):
    with pytest.raises(ResultsError, match="must end in a plain folder name"):
        run_plan(plan_scenario(scenario(tmp_path)), Path(folder), progress=False)
