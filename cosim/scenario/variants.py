"""The variants of a comparison scenario (`compare: variants:`), each planned like a scenario.

Every variant is its scenario deep-merged with the variant's overrides (as `extends`), checked
and wired before anything runs, so a bad variant is reported with the base file's problems.
`wire` is passed in by cosim.scenario.apply, which calls this: no import cycle between them.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

from cosim.errors import Problem, ScenarioError
from cosim.scenario.loader import merge
from cosim.scenario.schema import Scenario
from cosim.scenario.strict import Problems, convert


def slug(name: str) -> str:
    """A folder name for a variant ('RBF-SMC' -> 'rbf-smc'); never '.', '..' or hidden."""
    return re.sub(r"[^a-z0-9_.-]+", "_", name.lower()).strip("_.") or "variant"


def plan_variants(plan: Any, wire: Callable[..., Any]) -> dict[str, Any]:
    """Plan every variant of `plan` (a cosim.scenario.apply.Plan) with `wire`; one
    ScenarioError lists the problems of all of them."""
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
    plans: dict[str, Any] = {}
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
