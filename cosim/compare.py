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
import re
from pathlib import Path

from cosim.errors import Problem, ScenarioError
from cosim.scenario.apply import Plan, wire
from cosim.scenario.loader import merge
from cosim.scenario.schema import Scenario
from cosim.scenario.strict import Problems, convert


def slug(name: str) -> str:
    """A folder name for a variant ('RBF-SMC' -> 'rbf-smc')."""
    return re.sub(r"[^a-z0-9_.-]+", "_", name.lower()).strip("_") or "variant"


def plan_variants(plan: Plan) -> dict[str, Plan]:
    """Plan every variant of `plan`; one ScenarioError lists the problems of all of them."""
    cfg = plan.scenario.compare
    assert cfg is not None
    file = str(plan.file)
    found: list[Problem] = []
    if not cfg.variants:
        found.append(Problem(file, "compare.variants", "a comparison needs at least one variant"))
    for key, names, known in (
        ("tables", cfg.tables, plan.scenario.metrics),
        ("plots", cfg.plots, plan.scenario.plots),
    ):
        for i, name in enumerate(names):
            if name not in known:
                message = f"no {key[:-1] if key == 'plots' else 'metric'} named {name!r}"
                found.append(
                    Problem(file, f"compare.{key}[{i}]", f"{message}; known: {list(known)}")
                )
    if len(set(map(slug, cfg.variants))) != len(cfg.variants):
        found.append(Problem(file, "compare.variants", "variant names must differ as folders"))
    base = {k: v for k, v in plan.data.items() if k != "compare"}
    plans: dict[str, Plan] = {}
    for name, overrides in cfg.variants.items():
        where = f"compare.variants.{name}"
        problems = Problems(file, paths=plan.paths)
        if not isinstance(overrides, dict):
            found.append(Problem(file, where, "expected a mapping of overrides"))
            continue
        data = merge(base, overrides, (), {}, file)
        scenario = convert(Scenario, data, "", problems)
        try:
            if problems or scenario is None:
                raise ScenarioError(problems)
            scenario.name = plan.scenario.name
            plans[name] = wire(scenario, data, plan.file, problems)
        except ScenarioError as e:
            found += [Problem(file, f"{where}: {p.path}", p.message) for p in e.problems]
    if found:
        raise ScenarioError(found)
    return plans


def run_comparison(plan: Plan, folder: Path, progress: bool = True, stop_ns: int | None = None):
    """Run every variant, then tabulate and overlay. Returns {variant: RunResult}."""
    from cosim.plots import plot_comparison
    from cosim.recording import read_csv
    from cosim.report import comparison_table
    from cosim.run import run_plan
    from cosim.scenario.specs import plot_specs

    cfg = plan.scenario.compare
    assert cfg is not None
    results = {
        name: run_plan(p, folder / slug(name), progress=progress, stop_ns=stop_ns)
        for name, p in plan.variants.items()
    }
    runs = {name: r.metrics for name, r in results.items()}
    title = plan.scenario.description or plan.scenario.name
    lines = [f"# {title}", "", f"Variants: {', '.join(results)}.", ""]
    for metric in cfg.tables:
        if all(metric in m for m in runs.values()):
            stats = tuple(plan.scenario.metrics[metric].stats)
            lines += [comparison_table(runs, metric, stats=stats, title=metric), ""]
    (folder / "comparison.md").write_text("\n".join(lines))
    summary = {"variants": {n: str(r.folder) for n, r in results.items()}, "metrics": runs}
    (folder / "comparison.json").write_text(json.dumps(summary, indent=2) + "\n")
    recs = {name: read_csv(r.csv) for name, r in results.items()}
    end_s = min(float(rec.time[-1]) for rec in recs.values())
    for spec in plot_specs(plan.scenario):
        if spec.name in cfg.plots and spec.start < end_s:
            plot_comparison(recs, spec, folder)
    return results
