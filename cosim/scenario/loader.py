"""Read a scenario file: YAML -> (extends resolved) -> strict schema -> Scenario.

`extends: base.yaml` deep-merges this file over another (mappings merge key by key, anything
else is replaced; `null` removes a key). Problems name the file each key came from.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from cosim.errors import Problem, ScenarioError
from cosim.scenario.schema import Scenario
from cosim.scenario.strict import Problems, convert


def read_yaml(path: Path) -> dict:
    """Parse one YAML file into a mapping; ScenarioError (with line) if it is not one."""
    try:
        text = path.read_text()
    except OSError as e:
        raise ScenarioError([Problem(str(path), "", f"cannot read: {e.strerror}")]) from e
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        raise ScenarioError([Problem(str(path), "", f"{where}invalid YAML: {e}")]) from e
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ScenarioError([Problem(str(path), "", "expected a mapping at the top level")])
    return data


def merge(base: Any, over: Any, path: tuple, origin: dict, file: str) -> Any:
    """Deep merge `over` onto `base`; record in `origin` which file set each key path."""
    if isinstance(base, dict) and isinstance(over, dict):
        out = dict(base)
        for key, value in over.items():
            sub = path + (str(key),)
            if value is None and key in out:
                del out[key]
                continue
            out[key] = merge(base.get(key), value, sub, origin, file)
            origin[sub] = file  # this file touched the key: problems at it name this file
        return out
    _mark(over, path, origin, file)
    return over


def _mark(value: Any, path: tuple, origin: dict, file: str) -> None:
    origin[path] = file
    if isinstance(value, dict):
        for k, v in value.items():
            _mark(v, path + (str(k),), origin, file)


def resolve(path: Path, chain: tuple[Path, ...] = ()) -> tuple[dict, dict]:
    """The merged mapping of a scenario and its `extends` chain, plus the key origins.

    Files are named as the user gave them (parents relative to the file that extends them)."""
    shown, real = str(path), path.resolve()
    if real in chain:
        names = " -> ".join(p.name for p in chain + (real,))
        raise ScenarioError([Problem(shown, "extends", f"circular extends: {names}")])
    data = read_yaml(path)
    origin: dict = {}
    parent = data.get("extends")
    if isinstance(parent, str):
        ppath = path.parent / parent
        if not ppath.exists():
            raise ScenarioError([Problem(shown, "extends", f"no such file: {parent}")])
        base, origin = resolve(ppath, chain + (real,))
        own = {k: v for k, v in data.items() if k != "extends"}
        merged = merge(base, own, (), origin, shown)
        merged["extends"] = parent
        return merged, origin
    _mark(data, (), origin, shown)
    return data, origin


def origin_lookup(origin: dict, default: str):
    """A function key-path -> file that set it (longest known prefix)."""

    def find(path: str) -> str:
        parts = tuple(p for p in path.replace("[", ".[").split(".") if p and not p.startswith("["))
        while parts:
            if parts in origin:
                return origin[parts]
            parts = parts[:-1]
        return default

    return find


def load_scenario(path: str | Path) -> tuple[Scenario, dict, Problems]:
    """Parse and schema-check a scenario. Returns (scenario, merged mapping, problems so far).

    Raises ScenarioError at once only when the file cannot be read or parsed at all."""
    path = Path(path)
    data, origin = resolve(path)
    problems = Problems(str(path), origin_lookup(origin, str(path)))
    scenario = convert(Scenario, data, "", problems)
    if scenario is None:
        scenario = Scenario()
    if not scenario.name:
        scenario.name = path.stem
    return scenario, data, problems
