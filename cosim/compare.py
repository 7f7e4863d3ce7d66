"""Controller comparisons: one scenario, several variants, tables and overlaid plots.

    compare:
      variants:                  # name -> overrides deep-merged onto the scenario (as extends)
        SMC: {units: {ctrl: {controller: task_smc}}}
        RBF-SMC: {units: {ctrl: {controller: rbf_smc}}}
      tables: [pose_tracking]    # metrics tabulated across variants (layout of Tables 5.1-5.3)
      plots: [pose_errors]       # plots drawn with one line per variant

Every variant is planned (and so checked) before any runs. Each runs into
results/<name>/<variant>/ like a scenario of its own; the comparison writes comparison.md,
comparison.json and one PNG per compared plot into results/<name>/.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path

from cosim.results_folder import ResultsFolder
from cosim.scenario.apply import Plan
from cosim.scenario.variants import plan_variants, slug

__all__ = ["plan_variants", "run_comparison", "slug"]  # planning lives in cosim.scenario


def _stderr(text: str) -> None:
    print(text, file=sys.stderr)


def run_comparison(
    plan: Plan,
    folder: Path,
    progress: bool = True,
    stop_ns: int | None = None,
    note: Callable[[str], None] | None = None,
    fmt: str | None = None,
):
    """Run every variant, then tabulate and overlay. Returns {variant: RunResult}.

    The comparison folder is fresh and swapped in at the end like a run's (cosim.run)."""
    from cosim.plots import plot_comparison
    from cosim.recording import read_recording
    from cosim.report import AnalysisPlan
    from cosim.run import run_plan
    from cosim.tables import comparison_table

    cfg = plan.scenario.compare
    assert cfg is not None
    say = note or _stderr
    with ResultsFolder(folder, say) as rf:
        try:
            results = {
                name: run_plan(p, rf.path / slug(name), progress, stop_ns, note=say, fmt=fmt)
                for name, p in plan.variants.items()
            }
        except BaseException:
            rf.publish()  # the variants that ran stay, beside the failed one's manifest
            raise
        for r in results.values():  # their folders moved with the swap below
            r.folder = folder / r.folder.name
            r.csv = r.folder / r.csv.name
        runs = {name: r.metrics for name, r in results.items()}
        title = plan.scenario.description or plan.scenario.name
        lines = [f"# {title}", "", f"Variants: {', '.join(results)}.", ""]
        for metric in cfg.tables:
            if all(metric in m for m in runs.values()):
                stats = tuple(plan.scenario.metrics[metric].stats)
                lines += [comparison_table(runs, metric, stats=stats, title=metric), ""]
        (rf.path / "comparison.md").write_text("\n".join(lines))
        summary = {"variants": {n: str(r.folder) for n, r in results.items()}, "metrics": runs}
        (rf.path / "comparison.json").write_text(json.dumps(summary, indent=2) + "\n")
        recs = {n: read_recording(rf.path / r.folder.name / r.csv.name) for n, r in results.items()}
        for spec in AnalysisPlan.of(plan, stop_ns).plots:
            if spec.name in cfg.plots:
                plot_comparison(recs, spec, rf.path)
        rf.publish()
    return results
