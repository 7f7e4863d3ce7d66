"""Strict conversion of parsed YAML into the schema dataclasses, collecting every problem.

`convert(cls, data, path, problems)` returns an instance (or None where a value is unusable)
and appends a Problem for each unknown key, wrong type or bad value, with its key path.

The primitives refuse what would otherwise pass silently or crash later: non-finite numbers
(NaN, inf: the unit holding them is named, not the one that later computes with them),
durations beyond `MAX_DURATION_NS` or below the 1 ns resolution, fullwidth or other non-ASCII
digits, integers beyond int64. Messages quote at most a short prefix of a bad value.

Ranges of options are `Annotated[int, cosim.kind.Bound(ge=1)]` (cosim.scenario.options); the
primitives here (`duration`, `finite_number`) are what every number passes first. A dataclass
may define `check(self, path, problems, clean)` for rules that span fields; it runs after its
fields converted (`clean`: without a problem). A field with metadata `key` is not read from
the file: it holds the entry's key in the mapping that contains it (a metric's name).
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from pathlib import Path
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

from cosim.errors import Problem
from cosim.scenario.files import PathPolicy
from cosim.scenario.schema import Duration, InputPath, Value
from cosim.time import NS_PER_S, DurationRangeError, format_ns, parse_duration
from cosim.units.reading import InputFileError, shown

MAX_DURATION_NS = 1_000_000 * NS_PER_S  # 1e6 s (11.6 days): any duration in a scenario
INT64 = 2**63

_HINTS: dict[type, dict[str, Any]] = {}


class Problems(list):
    """A list of Problem bound to one file (origin lookup for extended scenarios).

    `paths` is where the scenario may read files (InputPath fields resolve through it)."""

    def __init__(
        self,
        file: str,
        origin: typing.Callable[[str], str] | None = None,
        paths: PathPolicy | None = None,
    ):
        super().__init__()
        self.file = file
        self.origin = origin
        self.paths = paths or PathPolicy.for_scenario(Path(file))
        self.broken_units: set[str] = set()  # reported once; references to them stay quiet

    def add(self, path: str, message: str) -> None:
        file = self.origin(path) if self.origin else self.file
        self.append(Problem(file, path, message))

    def file_of(self, path: str) -> str:
        """The file that set the key `path` (its folder is the base of relative paths)."""
        return self.origin(path) if self.origin else self.file

    def read_path(self, given: object, key: str) -> Path | None:
        """A file the scenario reads at key path `key`: resolved against the folder of the file
        that set the key, inside `paths`; None with a problem at `key` if refused."""
        try:
            return self.paths.resolve(given, Path(self.file_of(key)).parent)
        except InputFileError as e:
            self.add(key, str(e))
            return None

    def trial(self) -> Problems:
        """An empty list with the same file, origins and path policy (to try a conversion)."""
        return Problems(self.file, self.origin, self.paths)


def _hints(cls: type) -> dict[str, Any]:
    if cls not in _HINTS:
        _HINTS[cls] = get_type_hints(cls)
    return _HINTS[cls]


def _join(path: str, key: object) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else str(key)


def _got(data: Any) -> str:
    return shown(data) if isinstance(data, str) else shown_value(data)


def shown_value(data: Any, limit: int = 80) -> str:
    """A short repr of any parsed value (a long list or mapping is cut)."""
    r = repr(data)
    return r if len(r) <= limit else r[: limit - 3] + "..."


def _describe(tp: Any) -> str:
    if tp is Duration:
        return "a duration such as '1 ms' or 0.5 (seconds)"
    if tp is Value:
        return "a finite number or a list of finite numbers"
    if tp is InputPath:
        return "a file path"
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        return " or ".join(_describe(a) for a in get_args(tp) if a is not type(None))
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(tp))
    if origin in (list, tuple):
        return f"a list of {_describe(get_args(tp)[0])}"
    if origin is dict:
        return "a mapping"
    if dataclasses.is_dataclass(tp):
        return "a mapping"
    return {str: "a string", int: "an integer", float: "a number", bool: "true or false"}.get(
        tp, str(tp)
    )


def duration(data: Any) -> int:
    """A scenario duration in ns: 0 <= d <= MAX_DURATION_NS, not below 1 ns unless zero.

    ValueError (never OverflowError) naming what was expected."""
    if isinstance(data, float) and not math.isfinite(data):
        raise ValueError(f"expected a finite duration, got {data!r}")
    if isinstance(data, str) and len(data) > 80:
        raise ValueError(f"expected a duration such as '1 ms', got {shown(data)}")
    too_long = f"expected a duration <= {format_ns(MAX_DURATION_NS)}, got {_got(data)}"
    try:
        ns = parse_duration(data)
    except DurationRangeError:
        raise ValueError(too_long) from None
    except ValueError as e:
        raise ValueError(str(e) if not isinstance(data, str) else _duration_hint(data)) from None
    if ns < 0:
        raise ValueError(f"expected a duration >= 0, got {_got(data)}")
    if ns > MAX_DURATION_NS:
        raise ValueError(too_long)
    if ns == 0 and _nonzero(data):
        raise ValueError(f"{_got(data)} is below the 1 ns resolution of simulation time")
    return ns


def _duration_hint(text: str) -> str:
    if any(c.isdigit() and not c.isascii() for c in text):
        return f"expected ASCII digits in a duration, got {shown(text)}"
    try:
        parse_duration(text)
    except ValueError as e:
        message = str(e)
        return message if len(message) < 200 else f"not a duration: {shown(text)}"
    return f"not a duration: {shown(text)}"


def _nonzero(data: Any) -> bool:
    if isinstance(data, int | float):
        return data != 0
    digits = str(data).split("e")[0].split("E")[0]
    return any(c in "123456789" for c in digits)


def finite_number(data: Any) -> float:
    """A finite float from an int or float (not a bool); ValueError otherwise."""
    if isinstance(data, bool) or not isinstance(data, int | float):
        raise ValueError(f"expected a number, got {_got(data)}")
    if isinstance(data, int) and abs(data) >= INT64:
        raise ValueError(f"expected a number within int64 range, got {_got(data)}")
    value = float(data)
    if not math.isfinite(value):
        raise ValueError(f"expected a finite number, got {value!r}")
    return value


def convert(tp: Any, data: Any, path: str, problems: Problems) -> Any:
    """Convert `data` to type `tp`; on failure add a problem and return None."""
    if tp is Any:
        return data
    if tp is Duration:
        try:
            return duration(data)
        except ValueError as e:
            problems.add(path, str(e))
            return None
    if tp is Value:
        return _value(data, path, problems)
    if tp is InputPath:
        return _input_path(data, path, problems)
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        return _union(tp, data, path, problems)
    if origin is Literal:
        if data in get_args(tp) and type(data) is not bool:
            return data
        problems.add(path, f"expected {_describe(tp)}, got {_got(data)}")
        return None
    if origin is list or (origin is tuple and get_args(tp)[1:] == (Ellipsis,)):
        if not isinstance(data, list):
            problems.add(path, f"expected {_describe(tp)}, got {_got(data)}")
            return None
        items = [convert(get_args(tp)[0], v, _join(path, i), problems) for i, v in enumerate(data)]
        return items if origin is list else tuple(items)
    if origin is dict:
        if not isinstance(data, dict):
            problems.add(path, f"expected a mapping, got {_got(data)}")
            return None
        vt = get_args(tp)[1]
        out = {}
        for k, v in data.items():
            out[str(k)] = _keyed(convert(vt, v, _join(path, k), problems), k)
        return out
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
        problems.add(path, f"expected {_describe(tp)}, got {_got(data)}")
        return None
    if tp is int and abs(data) >= INT64:
        problems.add(path, f"expected an integer within int64 range, got {_got(data)}")
        return None
    if tp is float:
        try:
            return finite_number(data)
        except ValueError as e:
            problems.add(path, str(e))
            return None
    return data


def _union(tp: Any, data: Any, path: str, problems: Problems) -> Any:
    args = get_args(tp)
    if data is None and type(None) in args:
        return None
    for arg in args:
        if arg is type(None):
            continue
        trial = problems.trial()
        value = convert(arg, data, path, trial)
        if not trial:
            return value
    options = [a for a in args if a is not type(None)]
    if len(options) == 1:
        return convert(options[0], data, path, problems)
    problems.add(path, f"expected {_describe(tp)}, got {_got(data)}")
    return None


def _value(data: Any, path: str, problems: Problems) -> tuple[Any, ...] | None:
    """Numbers (an int stays an int: an Int64 is not rounded through a float), or booleans,
    or text, for ports of those types (the port's dtype checks the fit)."""
    items = data if isinstance(data, list) else [data]
    if items and (
        all(isinstance(v, bool) for v in items)
        or all(isinstance(v, str) for v in items)
        or all(isinstance(v, bytes) for v in items)  # YAML !!binary, for FMI Binary ports
    ):
        return tuple(items)
    if not items or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in items):
        problems.add(path, f"expected a number or a list of numbers, got {_got(data)}")
        return None
    out: list[Any] = []
    for i, v in enumerate(items):
        if isinstance(v, int) and -(2**63) <= v < 2**64:  # int64 and uint64 stay exact
            out.append(v)
            continue
        try:
            out.append(finite_number(v))
        except ValueError as e:
            where = _join(path, i) if isinstance(data, list) else path
            problems.add(where, str(e))
            return None
    return tuple(out)


def _input_path(data: Any, path: str, problems: Problems) -> str | None:
    """A path the scenario reads: resolved against the folder of the file that wrote it."""
    resolved = problems.read_path(data, path)
    return None if resolved is None else str(resolved)


def _key_field(cls: Any) -> str | None:
    """The field of a dataclass that holds its entry's key in the mapping (metadata key)."""
    return next((f.name for f in dataclasses.fields(cls) if f.metadata.get("key")), None)


def _keyed(value: Any, key: object) -> Any:
    """A mapping entry with its key written into its key field, if its class has one."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        name = _key_field(type(value))
        if name is not None:
            return dataclasses.replace(value, **{name: str(key)})
    return value


def _dataclass(cls: Any, data: Any, path: str, problems: Problems) -> Any:
    if data is None:
        data = {}
    if not isinstance(data, dict):
        problems.add(path, f"expected a mapping, got {_got(data)}")
        return None
    hints = _hints(cls)
    fields = {f.name for f in dataclasses.fields(cls)} - {_key_field(cls)}
    kwargs = {}
    before = len(problems)
    for key, value in data.items():
        if key not in fields:
            near = ", ".join(sorted(fields))
            problems.add(_join(path, key), f"unknown key {_got(key)}; expected one of: {near}")
            continue
        found = len(problems)
        converted = convert(hints[key], value, _join(path, key), problems)
        if converted is not None or (value is None and len(problems) == found):
            kwargs[key] = converted  # a refused null keeps the default, never a stray None
    obj = cls(**kwargs)
    check = getattr(obj, "check", None)
    if callable(check):
        check(path, problems, clean=len(problems) == before)
    return obj


def describe_type(tp: Any) -> str:
    """What a value of schema type `tp` must be, as the problems say it ('an integer')."""
    return _describe(tp)
