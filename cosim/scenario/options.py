"""A unit kind's options schema, applied to `units.<name>.options`: conversion and description.

The schema is a dataclass (cosim.kind): fields may nest dataclasses, fixed or variable tuples,
lists, Optional and Literal, and carry `Bound`/`Length` constraints through `Annotated`.
Conversion collects every problem with its full key path
(`units.robot.options.substeps: expected an integer >= 1 and <= 10000, got '2'`), rejects
keys the kind does not have, and turns a dataclass's own validation error (`__post_init__`)
into a problem at its path. Leaves are converted by the scenario's strict converter
(cosim.scenario.strict), so a number, a duration or a list reads the same in options as
anywhere else.

`describe_options` prints the same schema for `cosim describe KIND`.
"""

from __future__ import annotations

import dataclasses
import types
from typing import Annotated, Any, Union, get_args, get_origin, get_type_hints

from cosim.scenario.strict import Problems, convert, describe_type, shown_value

_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    if cls not in _HINTS:
        _HINTS[cls] = get_type_hints(cls, include_extras=True)
    return _HINTS[cls]


def _constraints(tp: Any) -> tuple[Any, list[Any]]:
    """(base type, constraint markers) of a possibly Annotated type."""
    if get_origin(tp) is Annotated:
        base, *meta = get_args(tp)
        return base, [m for m in meta if hasattr(m, "check") and hasattr(m, "describe")]
    return tp, []


def type_text(tp: Any) -> str:
    """'an integer >= 1', 'a list of 3 items (a number, a number, a number)', ..."""
    base, marks = _constraints(tp)
    origin = get_origin(base)
    if origin in (Union, types.UnionType):
        text = " or ".join(type_text(a) for a in get_args(base) if a is not type(None))
    elif origin is tuple:
        items = get_args(base)
        if len(items) == 2 and items[1] is Ellipsis:
            text = f"a list (each {type_text(items[0])})"
        else:
            text = f"a list of {len(items)} items ({', '.join(type_text(a) for a in items)})"
    elif origin is list:
        text = f"a list (each {type_text(get_args(base)[0])})"
    elif dataclasses.is_dataclass(base):
        keys = ", ".join(f.name for f in dataclasses.fields(base) if f.init)
        text = f"a mapping with keys {keys}"
    else:
        text = describe_type(base)
    return " ".join([text, *(m.describe() for m in marks)])


def convert_options(schema: Any, data: Any, path: str, problems: Problems) -> Any:
    """An instance of `schema` from the parsed `options` mapping, or None (problems added)."""
    before = len(problems)
    value = _convert(schema, {} if data is None else data, path, problems)
    return value if len(problems) == before else None


def _convert(tp: Any, data: Any, path: str, problems: Problems) -> Any:
    base, marks = _constraints(tp)
    origin = get_origin(base)
    if origin in (Union, types.UnionType):
        args = [a for a in get_args(base) if a is not type(None)]
        if data is None and len(args) < len(get_args(base)):
            return None
        if len(args) == 1:
            value = _convert(args[0], data, path, problems)
        else:  # the first alternative that takes it, else one problem naming them all
            for arg in args:
                trial = problems.trial()
                value = _convert(arg, data, path, trial)
                if not trial:
                    break
            else:
                problems.add(path, f"expected {type_text(tp)}, got {shown_value(data)}")
                return None
    elif dataclasses.is_dataclass(base):
        value = _dataclass(base, data, path, problems)
    elif origin is tuple:
        value = _tuple(base, data, path, problems)
    elif origin is list:
        value = _sequence(get_args(base)[0], data, path, problems, list)
    else:
        before = len(problems)
        value = convert(base, data, path, problems)
        if len(problems) > before and marks:  # say the whole expectation, e.g. '>= 1'
            del problems[before:]
            problems.add(path, f"expected {type_text(tp)}, got {data!r}")
            return None
    if value is not None:
        for m in marks:
            if not m.check(value):
                problems.add(path, f"expected {type_text(tp)}, got {data!r}")
                return None
    return value


def _sequence(item: Any, data: Any, path: str, problems: Problems, kind: type) -> Any:
    if not isinstance(data, list | tuple):
        problems.add(path, f"expected a list, got {data!r}")
        return None
    return kind(_convert(item, v, f"{path}[{i}]", problems) for i, v in enumerate(data))


def _tuple(tp: Any, data: Any, path: str, problems: Problems) -> Any:
    args = get_args(tp)
    if len(args) == 2 and args[1] is Ellipsis:
        return _sequence(args[0], data, path, problems, tuple)
    if not isinstance(data, list | tuple) or len(data) != len(args):
        problems.add(path, f"expected {type_text(tp)}, got {data!r}")
        return None
    pairs = enumerate(zip(args, data, strict=True))
    return tuple(_convert(a, v, f"{path}[{i}]", problems) for i, (a, v) in pairs)


def _dataclass(cls: Any, data: Any, path: str, problems: Problems) -> Any:
    if not isinstance(data, dict):
        problems.add(path, f"expected a mapping, got {data!r}")
        return None
    hints = _hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    kwargs, before = {}, len(problems)
    for key, value in data.items():
        where = f"{path}.{key}"
        if key not in fields:
            known = ", ".join(sorted(fields)) or "none"
            problems.add(where, f"unknown option {key!r}; expected one of: {known}")
            continue
        kwargs[key] = _convert(hints[key], value, where, problems)
    for name, f in fields.items():
        required = f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        if required and name not in data:
            problems.add(f"{path}.{name}", f"required: {type_text(hints[name])}")
    if len(problems) > before:
        return None
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as e:  # the dataclass's own checks (__post_init__)
        problems.add(path, str(e))
        return None


def option_rows(schema: Any) -> list[tuple[str, str, str, str]]:
    """(name, type text, default, doc) of every option of a schema, in field order."""
    rows = []
    hints = _hints(schema)
    for f in dataclasses.fields(schema):
        if not f.init:
            continue
        if f.default is not dataclasses.MISSING:
            default = "none" if f.default is None else repr(f.default)
        elif f.default_factory is not dataclasses.MISSING:
            default = repr(f.default_factory())
        else:
            default = "required"
        rows.append((f.name, type_text(hints[f.name]), default, f.metadata.get("doc", "")))
    return rows
