"""The layout of one vector of a step function, declared once as a table.

A controller's inputs u, outputs y, parameters p and internal state xi are each one dense
column vector made of named parts. Sizing and slicing them by hand (`SX.sym("p", 39)`,
`p[33:39]`) lets two swapped 6-vectors pass every check; a `Layout` is the single table
(name, size, unit, description, default) that everything else is derived from:

- `ports(values)`        the FMI/unit ports, in table order, with their start values;
- `symbol(name)`         the CasADi vector of the whole layout, and `split(v)` its named parts;
- `compose(**parts)`     the vector from named parts: a missing, unknown or mis-sized part is
                         an error, so an output cannot silently land in another's slot;
- `resolve(overrides)`   the defaults with user overrides applied: an unknown name or a
                         value of the wrong size is a `LayoutError` naming the field;
- `pack(values)` / `unpack(vector)` the numeric counterparts, for tests and tools.

The factories (controllers/smc.py, ...) hold only the mathematics between `split` and
`compose`. Splitting takes slices of one symbol, so the CasADi function, its serialization and
the generated C code are the same as with hand-written slices.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from cosim.errors import CosimError
from cosim.unit import Port


class LayoutError(CosimError, ValueError):
    """A value does not fit a layout: unknown field name, wrong size, part missing.

    Examples: `make_serial_smc(Kz=1)` (no field Kz), `make_pid(kp=[1, 2])` for 6 channels,
    `OUTPUTS.compose(tau=tau)` without `s` and `e`.
    """


@dataclass(frozen=True)
class Field:
    """One named part of a vector. `default` is broadcast to `size`; None means the factory
    computes it (e.g. gains from the nominal inertia) and must supply it to `resolve`."""

    name: str
    size: int
    unit: str = ""
    description: str = ""
    default: float | tuple[float, ...] | None = 0.0

    def __post_init__(self) -> None:
        if not self.name.isidentifier() or self.size < 1:
            raise ValueError(f"field {self.name!r}: names are identifiers, sizes >= 1")


class Layout:
    """An ordered table of fields: one vector of a step function (`what` names it in errors,
    e.g. "smc parameter")."""

    def __init__(self, what: str, fields: Iterable[Field]):
        self.what = what
        self.fields = tuple(fields)
        names = [f.name for f in self.fields]
        if len(set(names)) != len(names):
            raise ValueError(f"{what}: duplicate field names in {names}")
        self.slices: dict[str, slice] = {}
        k = 0
        for f in self.fields:
            self.slices[f.name] = slice(k, k + f.size)
            k += f.size
        self.size = k
        self._by_name = {f.name: f for f in self.fields}

    def __add__(self, other: Layout) -> Layout:
        """This table followed by `other`'s (a law that extends another's vector)."""
        return Layout(self.what, self.fields + other.fields)

    def named(self, what: str) -> Layout:
        """The same table under another name in error messages."""
        return Layout(what, self.fields)

    def __contains__(self, name: object) -> bool:
        return name in self._by_name

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.fields)

    def field(self, name: str) -> Field:
        if name not in self._by_name:
            raise LayoutError(f"unknown {self.what} {name!r}; known: {', '.join(self.names)}")
        return self._by_name[name]

    # --- numbers ---
    def value(self, name: str, value: object) -> np.ndarray:
        """`value` broadcast to the size of field `name` (a scalar fills the field)."""
        f = self.field(name)
        arr = np.asarray(value, dtype=float).ravel()
        if arr.size not in (1, f.size):
            raise LayoutError(
                f"{self.what} {name!r} needs 1 or {f.size} values, got {arr.size}"
            )
        return np.broadcast_to(arr, (f.size,)).astype(float)

    def resolve(
        self, overrides: Mapping[str, object], computed: Mapping[str, object] | None = None
    ) -> dict[str, np.ndarray]:
        """Every field's value: table default, replaced by `computed` (the factory's derived
        defaults), replaced by `overrides` (the user's). Unknown or mis-sized overrides raise
        LayoutError; all unknown names are listed at once."""
        unknown = sorted(set(overrides) - set(self._by_name))
        if unknown:
            raise LayoutError(
                f"unknown {self.what}(s) {unknown}; known: {', '.join(self.names)}"
            )
        merged: dict[str, object] = {f.name: f.default for f in self.fields}
        merged.update(computed or {})
        merged.update(overrides)
        missing = [name for name, v in merged.items() if v is None]
        if missing:
            raise ValueError(f"{self.what}: no default computed for {missing}")
        return {name: self.value(name, v) for name, v in merged.items()}

    def ports(self, values: Mapping[str, object] | None = None) -> tuple[Port, ...]:
        """The ports of the table; start values from `values`, else the table defaults."""
        values = values or {}
        out = []
        for f in self.fields:
            v = values.get(f.name, f.default)
            start = () if v is None else tuple(float(x) for x in self.value(f.name, v))
            out.append(Port(f.name, f.size, f.unit, f.description, start))
        return tuple(out)

    def pack(self, values: Mapping[str, object]) -> np.ndarray:
        """The vector from named values; fields not given take their table default."""
        resolved = self.resolve(values, {f.name: 0.0 for f in self.fields if f.default is None})
        return np.concatenate([resolved[f.name] for f in self.fields])

    def unpack(self, vector: np.ndarray) -> dict[str, np.ndarray]:
        """Named copies of the parts of a vector of this layout."""
        vector = np.asarray(vector, dtype=float).ravel()
        if vector.size != self.size:
            raise LayoutError(f"{self.what} vector has {vector.size} values, expected {self.size}")
        return {name: vector[s].copy() for name, s in self.slices.items()}

    # --- symbols ---
    def symbol(self, name: str) -> ca.SX:
        """A dense SX column of the layout's size (the function argument)."""
        return ca.SX.sym(name, self.size)

    def split(self, v: ca.SX) -> dict[str, ca.SX]:
        """Named parts of a symbolic vector of this layout; fields of size 1 as scalars."""
        if v.numel() != self.size:
            raise LayoutError(f"{self.what} vector has {v.numel()} entries, expected {self.size}")
        return {
            f.name: v[self.slices[f.name].start] if f.size == 1 else v[self.slices[f.name]]
            for f in self.fields
        }

    def compose(self, **parts: object) -> ca.SX:
        """The vector from named parts (any order): every field exactly once, each of its size
        (a scalar constant may fill a field of size 1)."""
        missing = [n for n in self.names if n not in parts]
        extra = sorted(set(parts) - set(self._by_name))
        if missing or extra:
            raise LayoutError(f"{self.what}: missing parts {missing}, unknown parts {extra}")
        pieces: list[Any] = []
        for f in self.fields:
            part: Any = parts[f.name]
            piece = part if isinstance(part, ca.SX) else ca.SX(part)
            if piece.numel() != f.size:
                raise LayoutError(
                    f"{self.what} {f.name!r} has {piece.numel()} entries, expected {f.size}"
                )
            pieces.append(ca.vec(piece) if piece.size2() != 1 else piece)
        out: ca.SX = ca.vertcat(*pieces)
        return out
