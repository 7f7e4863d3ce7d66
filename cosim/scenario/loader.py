"""Read a scenario file: YAML -> (extends resolved) -> strict schema -> Scenario.

`extends: base.yaml` deep-merges this file over another (mappings merge key by key, anything
else is replaced; `null` removes a key). Problems name the file each key came from.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import yaml

from cosim.errors import Problem, ScenarioError
from cosim.scenario.files import PathPolicy
from cosim.scenario.schema import Scenario, safe_stem
from cosim.scenario.strict import Problems, convert
from cosim.units.reading import MAX_SCENARIO_BYTES, InputFileError, read_text, shown

MAX_DEPTH = 32  # nesting of mappings and lists, aliases expanded (the shipped files use 6)
MAX_NODES = 200_000  # values after expanding aliases ("billion laughs" stops here)
MAX_EXTENDS = 8  # files in one extends chain
MAX_INT_DIGITS = 40  # an integer literal longer than this is a mistake, not a number

_Loader: type = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_MERGE = "tag:yaml.org,2002:merge"
_INT = "tag:yaml.org,2002:int"
_TIMESTAMP = "tag:yaml.org,2002:timestamp"
_QUOTED = re.compile(r"'[^'\s]{4,}'|\"[^\"\s]{4,}\"")  # short or spaced text stays


def read_yaml(path: Path) -> dict:
    """Parse one YAML file into a mapping; ScenarioError (with line) if it is not one.

    Bounded: at most MAX_SCENARIO_BYTES of a regular UTF-8 file, MAX_DEPTH levels, MAX_NODES
    values with aliases expanded, no self-referencing alias; duplicate keys are errors (YAML
    would keep the last one silently). Every problem found in the node tree is reported."""
    file = str(path)
    try:
        text = read_text(path, MAX_SCENARIO_BYTES)
    except InputFileError as e:
        raise ScenarioError([Problem(file, "", str(e))]) from None
    try:
        deep = _too_deep(text)
        if deep:
            raise ScenarioError([Problem(file, "", deep)])
        loader = _Loader(text)
        try:
            node = loader.get_single_node()
            found = _check_nodes(node, loader) if node is not None else []
            if found:
                raise ScenarioError([Problem(file, where, message) for where, message in found])
            data = loader.construct_document(node) if node is not None else None
        finally:
            loader.dispose()
    except yaml.MarkedYAMLError as e:
        raise ScenarioError([Problem(file, "", _yaml_message(e))]) from None
    except yaml.YAMLError as e:
        raise ScenarioError([Problem(file, "", f"invalid YAML: {type(e).__name__}")]) from None
    except (ValueError, OverflowError, RecursionError, MemoryError) as e:
        # e.g. a timestamp 2024-13-45, or an integer beyond Python's digit limit
        message = f"invalid YAML value: {type(e).__name__}"
        raise ScenarioError([Problem(file, "", message)]) from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ScenarioError([Problem(file, "", "expected a mapping at the top level")])
    return data


def _yaml_message(e: yaml.MarkedYAMLError) -> str:
    """Line, column and what the parser expected; never the offending text itself."""
    mark = e.problem_mark or e.context_mark
    where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
    what = e.problem or e.context or "syntax error"
    what = _QUOTED.sub("'...'", what)  # an alias or tag name is the file's text: not repeated
    return f"{where}invalid YAML: {what}"[:200]


def _too_deep(text: str) -> str | None:
    """Deep nesting, found from the event stream (not recursive) before composing."""
    depth = 0
    for event in yaml.parse(text, Loader=_Loader):
        if isinstance(event, yaml.CollectionStartEvent):
            depth += 1
            if depth > MAX_DEPTH:
                line = event.start_mark.line + 1 if event.start_mark else "?"
                return f"line {line}: nested deeper than {MAX_DEPTH} levels"
        elif isinstance(event, yaml.CollectionEndEvent):
            depth -= 1
    return None


def _key(node: yaml.Node) -> str:
    return str(node.value) if isinstance(node, yaml.ScalarNode) else "?"


def _line(node: yaml.Node) -> int:
    return node.start_mark.line + 1


def _check_nodes(root: yaml.Node, loader: Any) -> list[tuple[str, str]]:
    """Duplicate keys, self-referencing aliases, alias expansion and depth of a node tree.

    One iterative walk; each node is visited once (aliases share nodes), its expanded size
    and depth computed from its children's."""
    found: list[tuple[str, str]] = []
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    active: set[int] = set()
    stack: list[tuple[yaml.Node, str, bool]] = [(root, "", False)]
    while stack:
        node, where, done = stack.pop()
        nid = id(node)
        children = _children(node, where)
        if done:
            active.discard(nid)
            size[nid] = 1 + sum(size[id(c)] for c, _ in children)
            depth[nid] = 1 + max((depth[id(c)] for c, _ in children), default=0)
            if size[nid] > MAX_NODES or depth[nid] > MAX_DEPTH:
                limit = "values" if size[nid] > MAX_NODES else "levels"
                bound = MAX_NODES if limit == "values" else MAX_DEPTH
                found.append((where, f"line {_line(node)}: aliases expand to more than {bound} "
                              f"{limit}"))  # fmt: skip
                return found
            continue
        if nid in size:
            continue
        if nid in active:
            found.append((where, f"line {_line(node)}: an alias refers to a node that contains it"))
            return found
        if isinstance(node, yaml.ScalarNode):
            message = _bad_scalar(node, loader)
            if message:
                found.append((where, f"line {_line(node)}: {message}"))
        if isinstance(node, yaml.MappingNode):
            found += _duplicates(node, where)
        active.add(nid)
        stack.append((node, where, True))
        stack += [(c, w, False) for c, w in children if id(c) not in size]
    return found


def _bad_scalar(node: yaml.ScalarNode, loader: Any) -> str | None:
    if node.tag == _INT and len(node.value) > MAX_INT_DIGITS:
        return "integer literal too long"
    if node.tag == _TIMESTAMP:
        try:
            loader.construct_object(node)
        except ValueError:
            return "not a valid date or time (quote it to make it a string)"
    return None


def _children(node: yaml.Node, where: str) -> list[tuple[yaml.Node, str]]:
    if isinstance(node, yaml.SequenceNode):
        return [(c, f"{where}[{i}]") for i, c in enumerate(node.value)]
    if isinstance(node, yaml.MappingNode):
        out = []
        for k, v in node.value:
            sub = where if k.tag == _MERGE else (f"{where}.{_key(k)}" if where else _key(k))
            out += [(k, sub), (v, sub)]
        return out
    return []


def _duplicates(node: yaml.MappingNode, where: str) -> list[tuple[str, str]]:
    seen: dict[tuple[str, str], int] = {}
    out = []
    for k, _ in node.value:
        if k.tag == _MERGE:
            continue
        if not isinstance(k, yaml.ScalarNode):
            out.append((where, f"line {_line(k)}: a key must be a plain value, not a collection"))
            continue
        ident = (k.tag, k.value)
        if ident in seen:
            sub = f"{where}.{k.value}" if where else k.value
            out.append((sub, f"line {_line(k)}: duplicate key {shown(k.value)} (first at line "
                        f"{seen[ident]}); YAML would keep only the last"))  # fmt: skip
        else:
            seen[ident] = _line(k)
    return out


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


def resolve(path: Path, policy: PathPolicy, chain: tuple[Path, ...] = ()) -> tuple[dict, dict]:
    """The merged mapping of a scenario and its `extends` chain, plus the key origins.

    Files are named as the user gave them (parents relative to the file that extends them).
    A parent must be a regular file inside the policy's folders; chains are at most
    MAX_EXTENDS files long and must not loop."""
    shown_path, real = str(path), path.resolve()
    if real in chain:
        names = " -> ".join(p.name for p in chain + (real,))
        raise ScenarioError([Problem(shown_path, "extends", f"circular extends: {names}")])
    if len(chain) >= MAX_EXTENDS:
        message = f"an extends chain of more than {MAX_EXTENDS} files"
        raise ScenarioError([Problem(shown_path, "extends", message)])
    data = read_yaml(path)
    origin: dict = {}
    parent = data.get("extends")
    if isinstance(parent, str):
        try:
            policy.resolve(parent, path.parent, "scenario")
        except InputFileError as e:
            raise ScenarioError([Problem(shown_path, "extends", str(e))]) from None
        ppath = path.parent / parent
        base, origin = resolve(ppath, policy, chain + (real,))
        own = {k: v for k, v in data.items() if k != "extends"}
        merged = merge(base, own, (), origin, shown_path)
        merged["extends"] = parent
        return merged, origin
    _mark(data, (), origin, shown_path)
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


def load_scenario(
    path: str | Path, allow_paths: Iterable[str | Path] = ()
) -> tuple[Scenario, dict, Problems]:
    """Parse and schema-check a scenario. Returns (scenario, merged mapping, problems so far).

    Files the scenario reads (extends, FMUs, tables) must lie in the scenario file's folder
    tree or in one of `allow_paths` (`--allow-path`). Raises ScenarioError at once only when a
    file cannot be read or parsed at all."""
    path = Path(path)
    policy = PathPolicy.for_scenario(path, allow_paths)
    data, origin = resolve(path, policy)
    problems = Problems(str(path), origin_lookup(origin, str(path)), policy)
    scenario = convert(Scenario, data, "", problems)
    if scenario is None:
        scenario = Scenario()
    if not scenario.name:
        scenario.name = safe_stem(path.stem)
    return scenario, data, problems
