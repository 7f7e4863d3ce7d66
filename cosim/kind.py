"""What a unit kind declares so that scenarios can name it: the contract between the
orchestrator and every package that provides units (plants, signal sources, FMUs, third parties).

A kind is registered under the entry-point group `afp_cosim.units` of its distribution, the way
python-can registers its interfaces, so adding one needs no edit in cosim:

    [project.entry-points."afp_cosim.units"]
    serial_robot = "plant_exudyn.serial_robot:KIND"

`KIND` is a `UnitKind`: a one-line summary, the schema of `units.<name>.options` (a dataclass,
converted strictly: unknown keys, wrong types and out-of-range values are errors with their
full key path, all reported at once), the unit keys beyond the common ones that the kind reads
(kind `controller` reads `controller`, `fmi` and `build`), optionally the schemas of some of
those keys (converted the same way: `build` by the named controller's schema), and
`build(request) -> Unit`.

Option fields say what they mean with `option(default, "doc")`, and constrain their values with
`Annotated[int, Bound(ge=1)]` or `Annotated[list[float], Length(3)]`; `cosim describe KIND`
prints the same schema.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cosim.errors import CosimError
from cosim.unit import Unit

ENTRY_POINT_GROUP = "afp_cosim.units"


class KindError(CosimError, ValueError):
    """A unit's kind-specific configuration is wrong; `key` is the unit key at fault, relative
    to `units.<name>` (e.g. "controller", "options.file", "parameters.dt")."""

    def __init__(self, key: str, message: str):
        self.key = key
        super().__init__(message)


@dataclass(frozen=True)
class UnitRequest:
    """What a kind's `build` receives: everything checked against the kind's schema."""

    name: str  # the unit's scenario name
    options: Any  # an instance of the kind's options dataclass
    base: Path  # folder of the scenario file: relative paths are relative to it
    period_s: float  # the unit's step period (s)
    keys: Mapping[str, Any] = field(default_factory=dict)  # the kind's own unit keys, if given
    parameters: Mapping[str, Any] = field(default_factory=dict)  # units.<name>.parameters


@dataclass(frozen=True)
class UnitKind:
    """A unit kind: see the module docstring."""

    summary: str
    options: type  # a dataclass: the schema of units.<name>.options
    build: Callable[[UnitRequest], Unit]
    keys: tuple[str, ...] = ()  # unit keys beyond kind/period/parameters/inputs/options
    # schemas (options dataclasses) of some of those keys, given the keys as written: kind
    # controller checks `build` by the schema of the controller it names
    key_schemas: Callable[[Mapping[str, Any]], Mapping[str, type]] | None = None

    def __post_init__(self) -> None:
        if not dataclasses.is_dataclass(self.options):
            raise TypeError(f"kind options must be a dataclass, got {self.options!r}")


@dataclass(frozen=True)
class NoOptions:
    """The options schema of a kind that takes none."""


def option(default: Any = dataclasses.MISSING, doc: str = "", *, factory: Any = None) -> Any:
    """A dataclass field of an options schema with its one-line meaning (shown by `describe`)."""
    if factory is not None:
        return field(default_factory=factory, metadata={"doc": doc})
    return field(default=default, metadata={"doc": doc})


@dataclass(frozen=True)
class Bound:
    """A numeric range: `Annotated[int, Bound(ge=1)]` reads 'an integer >= 1'."""

    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None

    def check(self, value: Any) -> bool:
        return not (
            (self.ge is not None and value < self.ge)
            or (self.gt is not None and value <= self.gt)
            or (self.le is not None and value > self.le)
            or (self.lt is not None and value >= self.lt)
        )

    def describe(self) -> str:
        parts = [
            f"{op} {limit:g}"
            for op, limit in ((">=", self.ge), (">", self.gt), ("<=", self.le), ("<", self.lt))
            if limit is not None
        ]
        return " and ".join(parts)


@dataclass(frozen=True)
class Length:
    """A list of exactly `n` items: `Annotated[list[float], Length(3)]`."""

    n: int

    def check(self, value: Any) -> bool:
        return len(value) == self.n

    def describe(self) -> str:
        return f"of {self.n} items"


@dataclass(frozen=True)
class OneOf:
    """One of a set of values known only at run time (a solver table's keys):
    `Annotated[str, OneOf(("RK44", "RK67"))]`."""

    values: tuple[Any, ...]

    def check(self, value: Any) -> bool:
        return value in self.values

    def describe(self) -> str:
        return "(one of " + ", ".join(repr(v) for v in self.values) + ")"
