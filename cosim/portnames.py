"""Structured names of vector elements (`tau[1]` .. `tau[6]`): written and parsed here only.

The FMI structured naming convention maps a vector port to scalar variables; the CSV header
uses the same names prefixed by the unit (`robot.q[3]`). A size-1 port keeps its bare name.
Indices are 1-based; several indices (`a[1,2]`, matrices) are accepted when parsing.
"""

from __future__ import annotations

import re

_STRUCTURED = re.compile(r"^(?P<base>[^\[\]]+)\[(?P<idx>\d+(?:\s*,\s*\d+)*)\]$")


def element_names(name: str, size: int) -> list[str]:
    """("tau", 6) -> tau[1] .. tau[6]; size 1 -> [name]. ValueError for size < 1."""
    if size < 1:
        raise ValueError(f"port {name!r}: size must be >= 1, got {size}")
    if size == 1:
        return [name]
    return [f"{name}[{i}]" for i in range(1, size + 1)]


def split_name(text: str) -> tuple[str, tuple[int, ...]]:
    """'tau[3]' -> ('tau', (3,)); 'a[1, 2]' -> ('a', (1, 2)); 'y' -> ('y', ())."""
    m = _STRUCTURED.match(text)
    if m is None:
        return text, ()
    return m["base"], tuple(int(i) for i in m["idx"].split(","))


def group_names(names: list[str]) -> list[tuple[str, int]]:
    """Consecutive element names -> [(base, size)], checking that indices run 1..n.

    ['t', 'q[1]', 'q[2]'] -> [('t', 1), ('q', 2)]. ValueError for indices not starting at 1,
    an empty or a repeated base name."""
    groups: list[tuple[str, int]] = []
    seen: set[str] = set()
    i = 0
    while i < len(names):
        base, index = split_name(names[i])
        size = 1
        if index:
            size = 0
            while i + size < len(names) and names[i + size] == f"{base}[{size + 1}]":
                size += 1
            if size == 0:
                raise ValueError(f"column {names[i]!r}: vector indices must start at [1]")
        if not base or base in seen:
            raise ValueError(f"column {names[i]!r}: empty or repeated signal name")
        seen.add(base)
        groups.append((base, size))
        i += size
    return groups
