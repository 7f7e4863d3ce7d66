"""One run's analysis, one way: recording -> metrics -> tables -> plots -> report.

`AnalysisPlan.of` checks every metric and plot setting against the recorded signals before a
run (the checks of cosim.analysis_specs, which the schema, the wiring and the computation use)
and says which analyses a shortened run cannot make; `run` then writes metrics.json,
metrics.md and the PNGs of a finished run into its results folder. Nothing below imports this.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cosim.analysis_specs import MetricSpec, PlotSpec, check_metric, check_plot
from cosim.errors import AnalysisError, Problem, ScenarioError
from cosim.metrics import compute_metrics
from cosim.plots import build_figure, save_figure
from cosim.recording import Recording, read_recording
from cosim.results_folder import child
from cosim.tables import metrics_markdown
from cosim.time import to_s

if TYPE_CHECKING:
    from cosim.scenario.apply import Plan


def write_metrics(folder: str | Path, metrics: dict, title: str) -> tuple[Path, Path]:
    """Write metrics.json (full precision) and metrics.md (tables) into `folder`."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    json_path = folder / "metrics.json"
    md_path = folder / "metrics.md"
    json_path.write_text(json.dumps(metrics, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    md_path.write_text(metrics_markdown(metrics, title), encoding="utf-8")
    return json_path, md_path


def write_report(
    folder: str | Path,
    rec: Recording,
    metrics: Sequence[MetricSpec] = (),
    plots: Sequence[PlotSpec] = (),
    title: str = "",
) -> dict:
    """Analyse one run into its results folder: metrics.json, metrics.md and one PNG per plot.

    Returns the metrics dict. Bad specs raise ValueError before any file is written, so the
    caller can report them as a scenario problem.
    """
    names = [spec.name for spec in plots]
    if len(set(names)) != len(names):
        raise ValueError(f"plot names must be distinct, got {names}")
    values = compute_metrics(rec, metrics)
    figures = [(spec.name, build_figure(rec, spec)) for spec in plots]
    if metrics:
        write_metrics(folder, values, title or "Metrics")
    for name, fig in figures:
        save_figure(fig, folder, name)  # names checked by child() in save_figure
    return values


@dataclass
class AnalysisPlan:
    """The metrics and plots of one run, checked; `skipped` says which the run cannot make."""

    title: str
    metrics: list[MetricSpec] = field(default_factory=list)
    plots: list[PlotSpec] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)

    @classmethod
    def of(cls, plan: Plan, stop_ns: int | None = None) -> AnalysisPlan:
        """Check the scenario's metric and plot settings (ScenarioError listing them all)."""
        s = plan.scenario
        file = str(plan.file)
        sizes = {
            f"{u}.{p}": plan.system.units[u].description.output(p).size for u, p in plan.record
        }
        problems: list[Problem] = []
        metrics, plots = list(s.metrics.values()), list(s.plots.values())
        for m in metrics:
            found = check_metric(m, sizes)
            problems += [Problem(file, f"metrics.{m.name}.{key}", msg) for key, msg in found]
        for p in plots:
            found = check_plot(p, sizes)
            problems += [Problem(file, f"plots.{p.name}.{key}", msg) for key, msg in found]
            try:
                child(Path("."), p.name, ".png")
            except Exception as e:  # noqa: BLE001 - ResultsError: reported as a scenario problem
                problems.append(Problem(file, f"plots.{p.name}", str(e)))
        if problems:
            raise ScenarioError(problems)
        stop_s = to_s(stop_ns if stop_ns is not None else s.time.stop)
        return cls(s.description or s.name, metrics, plots).until(stop_s)

    def until(self, stop_s: float, stop: str = "stop") -> AnalysisPlan:
        """This analysis for a run that stops at stop_s (`stop`: how it is named in the
        notes): what starts at or after it is skipped, and says so."""
        keep_m = [m for m in self.metrics if m.start < stop_s]
        keep_p = [p for p in self.plots if p.start < stop_s]
        given = (("metric", self.metrics, keep_m), ("plot", self.plots, keep_p))
        skipped = [
            f"{what} {x.name!r} skipped: its window starts at {x.start:g} s, not before the "
            f"{stop} at {stop_s:g} s"
            for what, every, kept in given
            for x in every
            if x not in kept
        ]
        return AnalysisPlan(self.title, keep_m, keep_p, [*self.skipped, *skipped])

    def run(self, csv: Path, folder: Path, manifest: dict[str, Any], result: Any) -> None:
        """Analyse a finished run; AnalysisError (recorded in the manifest) if that fails."""
        if not self.metrics and not self.plots:
            return
        try:
            rec = read_recording(csv)
            result.metrics = write_report(folder, rec, self.metrics, self.plots, self.title)
        except Exception as e:
            manifest["analysis"] = {"status": "failed", "error": f"{type(e).__name__}: {e}"}
            raise AnalysisError(f"the run completed, its analysis failed: {e}") from e
        manifest["analysis"] = {"status": "completed"}
        result.plots = [child(result.folder, p.name, ".png") for p in self.plots]

    def run_partial(self, csv: Path, folder: Path) -> None:
        """After a failure: what the recorded part can show; never raises."""
        try:
            rec = read_recording(csv)
            end_s = float(rec.time[-1]) if len(rec) else 0.0
            metrics = [m for m in self.metrics if m.start < end_s]
            plots = [p for p in self.plots if p.start < end_s]
            write_report(folder, rec, metrics, plots, self.title)
        except Exception:  # noqa: BLE001 - the run's own error is what matters; the CSV stays
            pass
