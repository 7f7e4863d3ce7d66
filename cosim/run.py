"""Run a planned scenario and write its results folder.

results/<name>/
    timeseries.csv   recorded outputs, written in blocks (readable after a crash); or
    timeseries.npy   the same as NumPy records (`record: {format: npy}`, cosim.recording)
    manifest.json    resolved scenario, FMU hashes, seeds, versions, times, RTF, final status
    metrics.json/md  MAE/RMSE/RMS per component over the stated windows
    *.png            the scenario's plots

The folder is fresh per run and swapped in when the run ends (cosim.results_folder); the
manifest always ends in a final state: `completed`; `terminated` (a model asked the run to end
early, cosim.unit.StopRequested: `terminated_by` names the unit, the instant and the reason;
the results are analysed as for a completed run, exit code 0); `failed`; `interrupted` by a
signal (`signal`: SIGINT, SIGTERM or SIGHUP); on a link to another partition `peer_lost` (the
peer is gone), `link_timeout` (a value did not come in time) or `link_error` (a protocol or
setup error: cosim.errors.LinkError); and
`killed` for a run found unfinished by the next one. The real-time factor is that of the
simulation alone; the setup (FMU builds, unit start) is timed apart.
"""

from __future__ import annotations

import hashlib
import logging
import os
import platform
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING

from cosim.errors import CosimError, LinkError, RunStopped
from cosim.execution import Execution
from cosim.observers.progress import Progress
from cosim.observers.recorder import Recorder, make_recorder
from cosim.results_folder import InsideFolder, ResultsFolder, write_json
from cosim.scenario.apply import Plan
from cosim.time import to_s
from cosim.units.fmi_calls import LOGGER as FMU_LOGGER

if TYPE_CHECKING:
    from cosim.report import AnalysisPlan

PACKAGES = ("afp-cosim", "numpy", "casadi", "exudyn", "fmpy", "matplotlib", "pyyaml")
FINAL_STATES = (
    "completed",
    "terminated",
    "failed",
    "interrupted",
    "peer_lost",
    "link_timeout",
    "link_error",
    "killed",
)


@dataclass
class RunResult:
    folder: Path
    csv: Path  # the recorded time series (timeseries.csv or timeseries.npy)
    wall_s: float  # simulation only (initialisation excluded)
    sim_s: float
    setup_s: float = 0.0  # setup and start of the units, FMU builds included
    metrics: dict = field(default_factory=dict)
    plots: list[Path] = field(default_factory=list)
    overruns: dict | None = None  # real-time pacing statistics, if paced
    skipped: list[str] = field(default_factory=list)  # analyses not made, and why
    terminated_by: dict | None = None  # the unit that asked the run to end, when, why

    @property
    def real_time_factor(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else float("inf")


class _Terminate(BaseException):
    """Raised by the SIGTERM/SIGHUP handler; a BaseException so no `except Exception` in a
    unit swallows it."""

    def __init__(self, signal_name: str):
        self.signal_name = signal_name


@contextmanager
def _fmu_log(path: Path) -> Iterator[None]:
    """The FMUs' log messages (category, status, simulation time) go to the results folder's
    fmu.log while the run lasts; the file exists only if an FMU logged something."""
    handler = logging.FileHandler(path, encoding="utf-8", delay=True)
    handler.setFormatter(logging.Formatter("%(sim_time).9g s %(name)s %(message)s"))
    logger = logging.getLogger(FMU_LOGGER)
    level = logger.level
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    try:
        yield
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)
        handler.close()


@contextmanager
def _stop_signals() -> Iterator[dict]:
    """SIGTERM and SIGHUP stop the run like Ctrl-C does. The first signal lets the run write its
    final state; a second one is not held back (Ctrl-C again raises at once, SIGTERM again
    ends the process) for a run that hangs in its cleanup. Main thread only: elsewhere
    signals stay as they are.
    """
    fired: dict = {}
    if threading.current_thread() is not threading.main_thread():
        yield fired
        return

    def handler(signum: int, frame: object) -> None:
        if fired:
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
            return
        fired["signal"] = signal.Signals(signum).name
        raise _Terminate(fired["signal"])

    def sigint(signum: int, frame: object) -> None:
        if not fired:
            fired["signal"] = "SIGINT"
        raise KeyboardInterrupt

    saved = {s: signal.signal(s, handler) for s in (signal.SIGTERM, signal.SIGHUP)}
    saved[signal.SIGINT] = signal.signal(signal.SIGINT, sigint)
    try:
        yield fired
    finally:
        for s, previous in saved.items():
            signal.signal(s, previous)


def _stderr(text: str) -> None:
    print(text, file=sys.stderr)


def run_plan(
    plan: Plan,
    folder: Path,
    progress: bool = True,
    stop_ns: int | None = None,
    realtime: float | None = None,
    note: Callable[[str], None] = _stderr,
    fmt: str | None = None,
    label: str | None = None,
    inside: bool = False,
) -> RunResult:
    """Run `plan` into `folder` (fresh, swapped in at the end; the one it replaces is kept as
    `<folder>.prev`). On a failure the CSV and the manifest stay and the error is raised;
    a stop from outside raises RunStopped after the final state is written.

    `realtime` paces the run to the wall clock at that factor (1.0 = real time) and records
    overrun statistics in the manifest; the numbers are the same as without pacing. `fmt`
    ('csv', 'npy') overrides the scenario's `record.format`. `label` starts the progress lines
    (default `[name] `). `inside`: the folder lies in one a comparison owns (InsideFolder: no
    lock or `.prev` of its own), and progress lines are never overwritten in place."""
    s = plan.scenario
    stop = stop_ns if stop_ns is not None else s.time.stop
    analysis = preflight(plan, stop)  # what validate checks, before anything is written
    observers: list = []
    if progress:
        observers.append(Progress(label=label or f"[{s.name}] ", inline=not inside))
    pacer = None
    if realtime is not None:
        from cosim.observers.pacer import RealTimePacer

        pacer = RealTimePacer(realtime)
        observers.append(pacer)
    for line in analysis.skipped:
        note(f"note: {line}")
    rf: ResultsFolder | InsideFolder
    rf = InsideFolder(folder) if inside else ResultsFolder(folder, note)
    recorder = make_recorder(fmt or s.record.format, rf.path, plan.record, plan.record_period_ns)
    csv = recorder.path
    execution = Execution(plan.system, s.time.start, stop, [recorder, *observers])
    with rf:
        manifest = _manifest(plan, stop)
        manifest["skipped"] = analysis.skipped
        write_json(rf.path / "manifest.json", manifest)
        result = RunResult(rf.shown, rf.shown / csv.name, 0.0, to_s(stop - s.time.start))
        result.skipped = list(analysis.skipped)
        error: BaseException | None = None
        with _stop_signals() as fired:
            t0 = time.perf_counter()
            try:
                try:
                    with _fmu_log(rf.path / "fmu.log"):
                        execution.run()
                finally:
                    result.setup_s, result.wall_s = execution.setup_wall_s, execution.run_wall_s
                    manifest.update(_timings(result, execution, recorder, t0))
                manifest.update(_end_state(execution))
                if execution.terminated_by is not None:
                    analysis = analysis.until(to_s(execution.terminated_by.t_ns), "early stop")
                    manifest["skipped"] = result.skipped = list(analysis.skipped)
                    result.terminated_by = manifest["terminated_by"]
                    result.sim_s = to_s(execution.terminated_by.t_ns - s.time.start)
                analysis.run(csv, rf.path, manifest, result)
            except BaseException as e:  # every way out ends in a final state
                error = e
                manifest.update(_final_state(e, fired))
                if manifest["status"] == "failed":
                    analysis.run_partial(csv, rf.path)
            finally:
                manifest["fmus"] = _fmu_hashes(plan)
                _unit_statistics(plan, manifest["units"])
                manifest["events"] = _events(plan)
                if pacer is not None:
                    manifest["realtime"] = {"factor": realtime, **pacer.stats.as_dict()}
                    result.overruns = pacer.stats.as_dict()
                names = (p.name for p in rf.path.iterdir() if p.name != "manifest.json")
                manifest["outputs"] = sorted(names)
                write_json(rf.path / "manifest.json", manifest)
                rf.publish()
    if error is not None:
        if isinstance(error, KeyboardInterrupt | _Terminate):
            raise RunStopped(manifest["status"], manifest["signal"]) from None
        raise error
    return result


def _events(plan: Plan) -> dict:
    """Events (cosim.scenario.events) -> the simulation time they were raised at, s (or None)."""
    out = {}
    for name, e in plan.system.units.items():
        if e.description.kind == "event":
            ns = getattr(e.unit, "raised_ns", None)
            out[name] = None if ns is None else to_s(ns)
    return out


def _timings(result: RunResult, execution: Execution, recorder: Recorder, t0: float) -> dict:
    return {
        "wall_time_s": time.perf_counter() - t0,
        "setup_time_s": result.setup_s,
        "simulation_wall_time_s": result.wall_s,
        "real_time_factor": result.real_time_factor,
        "steps": execution.step_counts(),
        "rows_recorded": recorder.rows,
    }


def _end_state(execution: Execution) -> dict:
    """Manifest fields of a run that reached its end: the stop, or a stop a model asked for."""
    stop = execution.terminated_by
    if stop is None:
        return {"status": "completed"}
    by = {"unit": stop.unit, "time_s": to_s(stop.t_ns), "reason": stop.reason}
    if stop.completed_ns != stop.t_ns:
        by["completed_to_s"] = to_s(stop.completed_ns)  # the requesting step's end
    return {"status": "terminated", "terminated_by": by}


def _final_state(e: BaseException, fired: dict) -> dict:
    """Manifest fields of a run that did not complete."""
    if isinstance(e, KeyboardInterrupt | _Terminate) or "signal" in fired:
        name = fired.get("signal", "SIGINT")
        return {"status": "interrupted", "signal": name, "error": f"interrupted by {name}"}
    if isinstance(e, LinkError):  # peer_lost, link_timeout or link_error: what happened
        return {"status": e.final_state, "error": str(e)}
    if isinstance(e, CosimError):
        return {"status": "failed", "error": str(e)}
    return {"status": "failed", "error": f"internal error: {type(e).__name__}: {e}"}


def _manifest(plan: Plan, stop_ns: int) -> dict:
    seeds = {
        name: int(e.parameters["seed"][0])
        for name, e in plan.system.units.items()
        if "seed" in e.parameters
    }
    return {
        "scenario": plan.scenario.name,
        "file": str(plan.file),
        "resolved": plan.data,
        "start_s": to_s(plan.scenario.time.start),
        "stop_s": to_s(stop_ns),
        "seed": plan.scenario.seed,
        "unit_seeds": seeds,
        "units": {
            n: {"kind": e.description.kind, "period_s": to_s(e.period_ns)}
            for n, e in plan.system.units.items()
        },
        "versions": _versions(),
        "status": "running",
    }


def _versions() -> dict:
    out: dict[str, str | None] = {
        "python": platform.python_version(),
        "platform": platform.platform(),
    }
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def _unit_statistics(plan: Plan, units: dict) -> None:
    """A unit may report what it counted during the run (a bridged drive: the bridge's frames,
    bytes, gaps, losses) as `statistics` in its description's info, read after end()."""
    for name, e in plan.system.units.items():
        try:
            stats = e.unit.describe().info.get("statistics")
        except Exception:  # noqa: BLE001 - a unit that cannot describe itself reports nothing
            continue
        if stats is not None and name in units:
            units[name]["statistics"] = stats


def _fmu_hashes(plan: Plan) -> dict:
    """Provenance of every FMU a unit ran: `path` in its UnitDescription.info (after setup)."""
    hashes = {}
    for name, e in plan.system.units.items():
        try:
            path = e.unit.describe().info.get("path")
        except Exception:  # noqa: BLE001 - a unit that cannot describe itself has no FMU to name
            continue
        if path and Path(path).is_file():
            digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()
            hashes[name] = {"file": Path(path).name, "sha256": digest}
    return hashes


def preflight(plan: Plan, stop_ns: int | None = None) -> AnalysisPlan:
    """Everything `cosim run` checks before it touches the results folder, and `cosim validate`
    with it: the stop (given or the scenario's) against the units' periods, every metric and
    plot setting (ScenarioError listing all problems). Returns the checked analysis."""
    from cosim.algorithms.gauss_seidel import GaussSeidel
    from cosim.errors import Problem, ScenarioError
    from cosim.report import AnalysisPlan

    s = plan.scenario
    stop = stop_ns if stop_ns is not None else s.time.stop
    algo = GaussSeidel()
    for name, entry in plan.system.units.items():
        algo.add_unit(name, entry)
    found = algo.check_stop(s.time.start, stop)
    problems = [Problem(str(plan.file), "time.stop", message) for message in found]
    try:
        analysis = AnalysisPlan.of(plan, stop)
    except ScenarioError as e:
        problems += e.problems
    for name, variant in plan.variants.items():
        try:
            preflight(variant, stop_ns)
        except ScenarioError as e:
            where = f"compare.variants.{name}"
            problems += [Problem(p.file, f"{where}: {p.path}", p.message) for p in e.problems]
    if problems:
        raise ScenarioError(problems)
    return analysis
