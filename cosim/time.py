"""Simulation time is an integer count of nanoseconds; floats only at the edges.

Integer time makes multi-rate stepping exact: 1 ms and 34.483 ms (29 Hz) coexist on one timeline
without rounding drift, and two processes agree bit for bit on every instant.
"""

from __future__ import annotations

import re

NS_PER_S = 1_000_000_000

_UNIT_NS = {
    "ns": 1,
    "us": 1_000,
    "µs": 1_000,
    "ms": 1_000_000,
    "s": NS_PER_S,
    "min": 60 * NS_PER_S,
    "h": 3600 * NS_PER_S,
}
# ASCII digits only (`\d` would take '１' for 1), at most 30 of them, a short exponent
_DURATION = re.compile(
    r"^[ ]*([+-]?(?:[0-9]{1,30}\.?[0-9]{0,30}|\.[0-9]{1,30})(?:[eE][+-]?[0-9]{1,4})?)"
    r"[ ]*([a-zµ]{0,8})[ ]*$"
)
MAX_NS = 2**63 - 1  # int64 nanoseconds: about 292 years


class DurationRangeError(ValueError):
    """A well-formed duration that is not finite or does not fit int64 nanoseconds."""


def to_ns(seconds: float) -> int:
    """Seconds (float) -> nanoseconds (int), rounded to the nearest nanosecond.

    ValueError if not finite or outside int64 nanoseconds (never OverflowError)."""
    try:
        ns = float(seconds) * NS_PER_S
    except OverflowError:  # an int beyond float range
        ns = float("inf")
    if not abs(ns) <= MAX_NS:  # also catches NaN
        raise DurationRangeError(f"duration {seconds!r} s is not finite or beyond int64 ns")
    return int(round(ns))


def to_s(ns: int) -> float:
    """Nanoseconds (int) -> seconds (float)."""
    return ns / NS_PER_S


def parse_duration(value: object) -> int:
    """Parse a duration: a number (seconds) or a string with a unit ('1 ms', '34.483 ms').

    Returns nanoseconds. Raises ValueError naming what was expected (also for inf, NaN and
    values beyond int64 nanoseconds, so callers need catch nothing else).
    """
    if isinstance(value, bool):
        raise ValueError(f"expected a duration such as '1 ms' or 0.5 (seconds), got {value!r}")
    if isinstance(value, int | float):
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

    ns = (Decimal(number) * scale).to_integral_value()
    if abs(ns) > MAX_NS:
        raise DurationRangeError(f"duration {number} x {scale} ns is beyond int64 nanoseconds")
    return int(ns)


def format_ns(ns: int) -> str:
    """Human-readable duration, e.g. 34483000 -> '34.483 ms'."""
    for unit, scale in (("s", NS_PER_S), ("ms", 1_000_000), ("us", 1_000)):
        if abs(ns) >= scale:
            return f"{ns / scale:g} {unit}"
    return f"{ns} ns"
