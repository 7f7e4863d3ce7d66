"""Run a planned scenario and write its results folder.

results/<name>/
    timeseries.csv   recorded outputs, written incrementally (readable after a crash)
    manifest.json    resolved scenario, FMU hashes, seeds, versions, wall time, RTF, status
    metrics.json/md  MAE/RMSE/RMS per component over the stated windows
    *.png            the scenario's plots
"""

from __future__ import annotations

import hashlib
import json
import platform
import time
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

from cosim.execution import Execution
from cosim.observers.progress import Progress
from cosim.observers.recorder import CsvRecorder
from cosim.scenario.apply import Plan
from cosim.time import to_s

PACKAGES = ("afp-cosim", "numpy", "casadi", "exudyn", "fmpy", "matplotlib", "pyyaml")


@dataclass
class RunResult:
    folder: Path
    csv: Path
    wall_s: float
    sim_s: float
    metrics: dict = field(default_factory=dict)
    plots: list[Path] = field(default_factory=list)
    overruns: dict | None = None  # real-time pacing statistics, if paced

    @property
    def real_time_factor(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else float("inf")


def run_plan(
    plan: Plan,
    folder: Path,
    progress: bool = True,
    stop_ns: int | None = None,
    realtime: float | None = None,
):
    """Run `plan` into `folder`; on a unit failure the CSV and a failed manifest stay.

    `realtime` paces the run to the wall clock at that factor (1.0 = real time) and records
    overrun statistics in the manifest; the numbers are the same as without pacing."""
    folder.mkdir(parents=True, exist_ok=True)
    csv = folder / "timeseries.csv"
    s = plan.scenario
    stop = stop_ns if stop_ns is not None else s.time.stop
    recorder = CsvRecorder(csv, plan.record, plan.record_period_ns)
    observers: list = [recorder]
    if progress:
        observers.append(Progress(label=f"[{s.name}] "))
    pacer = None
    if realtime is not None:
        from cosim.observers.pacer import RealTimePacer

        pacer = RealTimePacer(realtime)
        observers.append(pacer)
    execution = Execution(plan.system, s.time.start, stop, observers)
    manifest = _manifest(plan, stop)
    _write_json(folder / "manifest.json", manifest)
    t0 = time.perf_counter()
    try:
        execution.run()
    except BaseException as e:
        manifest.update(status="failed", error=str(e), wall_time_s=time.perf_counter() - t0)
        manifest["rows_recorded"] = recorder.rows
        if pacer is not None:
            manifest["realtime"] = {"factor": realtime, **pacer.stats.as_dict()}
        _write_json(folder / "manifest.json", manifest)
        _analyse_partial(plan, csv, folder)
        raise
    wall = time.perf_counter() - t0
    result = RunResult(folder, csv, wall, to_s(stop - s.time.start))
    result.metrics, result.plots = _analyse(plan, csv, folder)
    manifest.update(
        status="completed",
        wall_time_s=wall,
        real_time_factor=result.real_time_factor,
        steps=execution.step_counts(),
        rows_recorded=recorder.rows,
        fmus=_fmu_hashes(plan),
        outputs=sorted(p.name for p in folder.iterdir() if p.name != "manifest.json"),
    )
    if pacer is not None:
        manifest["realtime"] = {"factor": realtime, **pacer.stats.as_dict()}
        result.overruns = pacer.stats.as_dict()
    _write_json(folder / "manifest.json", manifest)
    return result


def _analyse(plan: Plan, csv: Path, folder: Path) -> tuple[dict, list[Path]]:
    """Metrics and plots of what the CSV holds; those whose window starts after its last row
    are skipped (a run shortened with --stop, or one that failed)."""
    from cosim.recording import read_csv
    from cosim.report import write_report
    from cosim.scenario.specs import metric_specs, plot_specs

    s = plan.scenario
    if not s.metrics and not s.plots:
        return {}, []
    rec = read_csv(csv)
    end_s = float(rec.time[-1]) if len(rec) else 0.0
    plots = [p for p in plot_specs(s) if p.start < end_s]
    specs = [m for m in metric_specs(s) if m.start < end_s]
    metrics = write_report(folder, rec, specs, plots, s.description or s.name)
    return metrics, [folder / f"{p.name}.png" for p in plots]


def _analyse_partial(plan: Plan, csv: Path, folder: Path) -> None:
    """After a failure: plots of what was recorded, if there is anything to show."""
    try:
        _analyse(plan, csv, folder)
    except Exception:  # the run's own error is what matters; the CSV stays either way
        pass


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


def _fmu_hashes(plan: Plan) -> dict:
    hashes = {}
    for name, e in plan.system.units.items():
        path = getattr(e.unit, "fmu_path", None) or getattr(e.unit, "path", None)
        if path and Path(path).is_file():
            digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()
            hashes[name] = {"file": Path(path).name, "sha256": digest}
    return hashes


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=2, default=str) + "\n")
    tmp.replace(path)
