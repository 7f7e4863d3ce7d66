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
import multiprocessing
import pickle
import sys
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from cosim.errors import CosimError
from cosim.results_folder import ResultsFolder
from cosim.scenario.apply import Plan
from cosim.scenario.variants import plan_variants, slug

__all__ = ["plan_variants", "run_comparison", "slug"]  # planning lives in cosim.scenario


def _stderr(text: str) -> None:
    print(text, file=sys.stderr)


def _label(plan: Plan, variant: str) -> str:
    return f"[{plan.scenario.name}/{variant}] "


def _in_turn(plan: Plan, into: Path, progress, stop_ns, fmt, say, jobs) -> dict:
    """The variants one after the other: {name: (RunResult, None) or (None, its CosimError)}.

    A variant that fails does not stop the others (their results are what the comparison is
    for); an interruption (Ctrl-C, SIGTERM) stops them all at once."""
    from cosim.run import run_plan

    outcomes: dict = {}
    for name, p in plan.variants.items():
        try:
            result = run_plan(
                p, into / slug(name), progress, stop_ns,
                note=say, fmt=fmt, label=_label(plan, name), inside=True,
            )  # fmt: skip
            outcomes[name] = (result, None)
        except CosimError as e:
            outcomes[name] = (None, e)
    return outcomes


def _in_processes(plan: Plan, into: Path, progress, stop_ns, fmt, say, jobs) -> dict:
    """The variants in a pool of `jobs` processes (spawned: no state shared with this one)."""
    allow = plan.paths.roots[1:] if plan.paths is not None else ()
    context = multiprocessing.get_context("spawn")
    workers = min(jobs, len(plan.variants))
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        futures = {
            name: pool.submit(
                _run_variant,
                plan.file,
                tuple(allow),
                name,
                into / slug(name),
                progress,
                stop_ns,
                fmt,
                _label(plan, name),
            )  # fmt: skip
            for name in plan.variants
        }
        outcomes = {name: f.result() for name, f in futures.items()}
    for _, error in outcomes.values():
        if error is not None and not isinstance(error, CosimError):
            raise error  # an interruption or an internal error: not a variant's own failure
    return outcomes


def _run_variant(file, allow, name, folder, progress, stop_ns, fmt, label):
    """One variant in a worker process: (RunResult, None) or (None, the error it raised)."""
    from cosim.run import run_plan
    from cosim.scenario.apply import plan_scenario

    try:
        variant = plan_scenario(file, allow).variants[name]
        result = run_plan(variant, folder, progress, stop_ns, fmt=fmt, label=label, inside=True)
        return result, None
    except BaseException as e:  # noqa: BLE001 - handed to the parent, which raises it
        return None, _portable(e)


def _portable(error: BaseException) -> BaseException:
    """The error itself if it survives pickling, else a CosimError with its message."""
    try:
        pickle.loads(pickle.dumps(error))
    except Exception:  # noqa: BLE001 - any pickling failure: fall back to the text
        return CosimError(f"{type(error).__name__}: {error}")
    return error


def run_comparison(
    plan: Plan,
    folder: Path,
    progress: bool = True,
    stop_ns: int | None = None,
    note: Callable[[str], None] | None = None,
    fmt: str | None = None,
    jobs: int = 1,
):
    """Run every variant, then tabulate and overlay. Returns {variant: RunResult}.

    The comparison folder is fresh and swapped in at the end like a run's (cosim.run), with
    one lock and one `.prev` for all its variants. `jobs` > 1 runs the variants in that many
    processes (each plans the scenario again from its file, so `plan` must be as planned from
    it); every variant computes the same numbers either way. A variant that fails does not
    stop the others: the tables and plots are made of the variants that completed, the
    failed ones are listed with their cause in comparison.md/.json, and then the first
    failure in variant order is raised (the run's exit code says it failed)."""
    from cosim.plots import plot_comparison
    from cosim.recording import read_recording
    from cosim.report import AnalysisPlan
    from cosim.tables import comparison_table

    cfg = plan.scenario.compare
    assert cfg is not None
    say = note or _stderr
    with ResultsFolder(folder, say) as rf:
        try:
            runs_of = _in_processes if jobs > 1 and len(plan.variants) > 1 else _in_turn
            outcomes = runs_of(plan, rf.path, progress, stop_ns, fmt, say, jobs)
        except BaseException:
            rf.publish()  # the variants that ran stay, beside the interrupted one's manifest
            raise
        results = {n: r for n, (r, e) in outcomes.items() if e is None}
        failed = {n: e for n, (_, e) in outcomes.items() if e is not None}
        for r in results.values():  # their folders moved with the swap below
            r.folder = folder / r.folder.name
            r.csv = r.folder / r.csv.name
        runs = {name: r.metrics for name, r in results.items()}
        title = plan.scenario.description or plan.scenario.name
        lines = [f"# {title}", "", f"Variants: {', '.join(results) or 'none completed'}.", ""]
        lines += [f"Failed: {n}: {e}" for n, e in failed.items()] + ([""] if failed else [])
        for metric in cfg.tables:
            if runs and all(metric in m for m in runs.values()):
                stats = tuple(plan.scenario.metrics[metric].stats)
                lines += [comparison_table(runs, metric, stats=stats, title=metric), ""]
        (rf.path / "comparison.md").write_text("\n".join(lines))
        summary = {
            "variants": {n: str(r.folder) for n, r in results.items()},
            "metrics": runs,
            "failed": {n: str(e) for n, e in failed.items()},
        }
        (rf.path / "comparison.json").write_text(json.dumps(summary, indent=2) + "\n")
        recs = {n: read_recording(rf.path / r.folder.name / r.csv.name) for n, r in results.items()}
        for spec in AnalysisPlan.of(plan, stop_ns).plots:
            if recs and spec.name in cfg.plots:
                plot_comparison(recs, spec, rf.path)
        rf.publish()
    for error in failed.values():
        raise error
    return results
