"""Simulation time is an integer count of nanoseconds; floats only at the edges.

Integer time makes multi-rate stepping exact: 1 ms and 34.483 ms (29 Hz) coexist on one timeline
without rounding drift, and two processes agree bit for bit on every instant.
"""

from __future__ import annotations

import math
import re
from typing import NewType

from cosim.errors import CosimError

NS_PER_S = 1_000_000_000
Duration = NewType("Duration", int)  # a schema type: nanoseconds; YAML 0.5 (s) or "34.483 ms"

_UNIT_NS = {
    "ns": 1,
    "us": 1_000,
    "µs": 1_000,
    "ms": 1_000_000,
    "s": NS_PER_S,
    "min": 60 * NS_PER_S,
    "h": 3600 * NS_PER_S,
}
_DURATION = re.compile(
    r"^[ \t]*([+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?)[ \t]*([a-zµ]*)[ \t]*$"
)
MAX_NS = 2**63 - 1  # int64 nanoseconds, as libcosim: about 292 years


_TOO_LARGE = f"is too large (at most {MAX_NS // NS_PER_S} s)"


class DurationRangeError(CosimError, ValueError):
    """A well-formed duration that is not finite or does not fit int64 nanoseconds."""


def to_ns(seconds: float) -> int:
    """Seconds (float) -> nanoseconds (int), rounded to the nearest nanosecond."""
    return int(round(seconds * NS_PER_S))


def to_s(ns: int) -> float:
    """Nanoseconds (int) -> seconds (float)."""
    return ns / NS_PER_S


def parse_duration(value: object) -> int:
    """Parse a duration: a number (seconds) or a string with a unit ('1 ms', '34.483 ms').

    Returns nanoseconds. Raises ValueError naming what was expected (also for values that are
    not finite or do not fit int64 nanoseconds). Digits are ASCII only.
    """
    return _bounded(_parse(value), value)


def _bounded(ns: int, value: object) -> int:
    if abs(ns) > MAX_NS:
        raise DurationRangeError(f"duration {value!r} {_TOO_LARGE}")
    return ns


def _parse(value: object) -> int:
    if isinstance(value, bool):
        raise ValueError(f"expected a duration such as '1 ms' or 0.5 (seconds), got {value!r}")
    if isinstance(value, int | float):
        if not math.isfinite(value):
            raise DurationRangeError(f"expected a finite duration, got {value!r}")
        if abs(value) > MAX_NS / NS_PER_S:
            raise DurationRangeError(f"duration {value!r} {_TOO_LARGE}")
        return to_ns(float(value))
    if isinstance(value, str):
        m = _DURATION.match(value)
        if m:
            number, unit = m.groups()
            unit = unit or "s"
            if unit in _UNIT_NS:
                # Decimal arithmetic on the text avoids float rounding for '34.483 ms'.
                return _exact_ns(number, _UNIT_NS[unit])
            raise ValueError(
                f"unknown time unit {unit!r} in {value!r}; expected one of {', '.join(_UNIT_NS)}"
            )
    raise ValueError(f"expected a duration such as '1 ms' or 0.5 (seconds), got {value!r}")


def _exact_ns(number: str, scale: int) -> int:
    from decimal import Decimal

    try:
        value = Decimal(number) * scale
    except ArithmeticError:  # decimal.Overflow for an exponent such as 1e9999999
        raise DurationRangeError(f"duration {number[:40]!r} is too large") from None
    if not value.is_finite() or abs(value) > MAX_NS:
        raise DurationRangeError(f"duration {number!r} {_TOO_LARGE}")
    return int(value.to_integral_value())


def format_ns(ns: int) -> str:
    """Human-readable duration, e.g. 34483000 -> '34.483 ms'."""
    for unit, scale in (("s", NS_PER_S), ("ms", 1_000_000), ("us", 1_000)):
        if abs(ns) >= scale:
            return f"{ns / scale:g} {unit}"
    return f"{ns} ns"
