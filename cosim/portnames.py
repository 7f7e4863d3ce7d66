"""Structured names of vector elements (`tau[1]` .. `tau[6]`): written and parsed here only.

The FMI structured naming convention maps a vector port to scalar variables; the CSV header
uses the same names prefixed by the unit (`robot.q[3]`). A size-1 port keeps its bare name.
Indices are 1-based; several indices (`a[1,2]`, matrices) are accepted when parsing.
A connection may select elements of a port: `y[2]` (one) or `y[1:3]` (elements 1 to 3,
inclusive, as the FMI structured names and Modelica count them): `selection`.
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


_SELECTION = re.compile(r"^(?P<base>[^\[\]]+)\[\s*(?P<a>\d+)\s*(?::\s*(?P<b>\d+)\s*)?\]$")


def selection(text: str) -> tuple[str, tuple[int, ...] | None]:
    """'y' -> ('y', None); 'y[2]' -> ('y', (1,)); 'y[1:3]' -> ('y', (0, 1, 2)): 0-based
    element indices of the 1-based, inclusive selection. ValueError for `y[0]`, `y[3:1]`."""
    if "[" not in text:
        return text, None
    m = _SELECTION.match(text)
    if m is None:
        raise ValueError(f"{text!r}: an element selection is port[i] or port[i:j] (1-based)")
    a = int(m["a"])
    b = int(m["b"]) if m["b"] is not None else a
    if a < 1 or b < a:
        raise ValueError(f"{text!r}: elements count from 1 and i:j needs i <= j")
    return m["base"], tuple(range(a - 1, b))


def selection_text(port: str, elements: tuple[int, ...] | None) -> str:
    """The inverse of `selection` (for messages): ('y', (0, 1, 2)) -> 'y[1:3]'."""
    if elements is None:
        return port
    if len(elements) == 1:
        return f"{port}[{elements[0] + 1}]"
    return f"{port}[{elements[0] + 1}:{elements[-1] + 1}]"
