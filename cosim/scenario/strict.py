"""Strict conversion of parsed YAML into the schema dataclasses, collecting every problem.

`convert(cls, data, path, problems)` returns an instance (or None where a value is unusable)
and appends a Problem for each unknown key, wrong type or bad duration, with its key path.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

from cosim.errors import Problem
from cosim.scenario.schema import Duration, Value
from cosim.time import parse_duration

_HINTS: dict[type, dict[str, Any]] = {}


class Problems(list):
    """A list of Problem bound to one file (origin lookup for extended scenarios)."""

    def __init__(self, file: str, origin: typing.Callable[[str], str] | None = None):
        super().__init__()
        self.file = file
        self.origin = origin
        self.broken_units: set[str] = set()  # reported once; references to them stay quiet

    def add(self, path: str, message: str) -> None:
        file = self.origin(path) if self.origin else self.file
        self.append(Problem(file, path, message))


def _hints(cls: type) -> dict[str, Any]:
    if cls not in _HINTS:
        _HINTS[cls] = get_type_hints(cls)
    return _HINTS[cls]


def _join(path: str, key: object) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else str(key)


def _describe(tp: Any) -> str:
    if tp is Duration:
        return "a duration such as '1 ms' or 0.5 (seconds)"
    if tp is Value:
        return "a number or a list of numbers"
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        return " or ".join(_describe(a) for a in get_args(tp) if a is not type(None))
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(tp))
    if origin is list:
        return f"a list of {_describe(get_args(tp)[0])}"
    if origin is dict:
        return "a mapping"
    if dataclasses.is_dataclass(tp):
        return "a mapping"
    return {str: "a string", int: "an integer", float: "a number", bool: "true or false"}.get(
        tp, str(tp)
    )


def convert(tp: Any, data: Any, path: str, problems: Problems) -> Any:
    """Convert `data` to type `tp`; on failure add a problem and return None."""
    if tp is Any:
        return data
    if tp is Duration:
        try:
            return parse_duration(data)
        except ValueError as e:
            problems.add(path, str(e))
            return None
    if tp is Value:
        return _value(data, path, problems)
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        return _union(tp, data, path, problems)
    if origin is Literal:
        if data in get_args(tp) and type(data) is not bool:
            return data
        problems.add(path, f"expected {_describe(tp)}, got {data!r}")
        return None
    if origin is list:
        if not isinstance(data, list):
            problems.add(path, f"expected {_describe(tp)}, got {data!r}")
            return None
        return [convert(get_args(tp)[0], v, _join(path, i), problems) for i, v in enumerate(data)]
    if origin is dict:
        if not isinstance(data, dict):
            problems.add(path, f"expected a mapping, got {data!r}")
            return None
        vt = get_args(tp)[1]
        return {str(k): convert(vt, v, _join(path, k), problems) for k, v in data.items()}
    if dataclasses.is_dataclass(tp):
        return _dataclass(tp, data, path, problems)
    return _scalar(tp, data, path, problems)


def _scalar(tp: Any, data: Any, path: str, problems: Problems) -> Any:
    ok = (
        (tp is bool and isinstance(data, bool))
        or (tp is int and isinstance(data, int) and not isinstance(data, bool))
        or (tp is float and isinstance(data, int | float) and not isinstance(data, bool))
        or (tp is str and isinstance(data, str))
    )
    if not ok:
        problems.add(path, f"expected {_describe(tp)}, got {data!r}")
        return None
    return float(data) if tp is float else data


def _union(tp: Any, data: Any, path: str, problems: Problems) -> Any:
    args = get_args(tp)
    if data is None and type(None) in args:
        return None
    for arg in args:
        if arg is type(None):
            continue
        trial = Problems(problems.file)
        value = convert(arg, data, path, trial)
        if not trial:
            return value
    options = [a for a in args if a is not type(None)]
    if len(options) == 1:
        return convert(options[0], data, path, problems)
    problems.add(path, f"expected {_describe(tp)}, got {data!r}")
    return None


def _value(data: Any, path: str, problems: Problems) -> tuple[float, ...] | None:
    items = data if isinstance(data, list) else [data]
    if items and all(isinstance(v, int | float) and not isinstance(v, bool) for v in items):
        return tuple(float(v) for v in items)
    problems.add(path, f"expected a number or a list of numbers, got {data!r}")
    return None


def _dataclass(cls: Any, data: Any, path: str, problems: Problems) -> Any:
    if data is None:
        data = {}
    if not isinstance(data, dict):
        problems.add(path, f"expected a mapping, got {data!r}")
        return None
    hints = _hints(cls)
    fields = {f.name for f in dataclasses.fields(cls)}
    kwargs = {}
    for key, value in data.items():
        if key not in fields:
            near = ", ".join(sorted(fields))
            problems.add(_join(path, key), f"unknown key {key!r}; expected one of: {near}")
            continue
        converted = convert(hints[key], value, _join(path, key), problems)
        if converted is not None or value is None:
            kwargs[key] = converted
    return cls(**kwargs)


def describe_type(tp: Any) -> str:
    """What a value of schema type `tp` must be, as the problems say it ('an integer')."""
    return _describe(tp)
