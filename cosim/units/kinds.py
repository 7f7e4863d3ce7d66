"""The unit kinds a scenario can name, found through entry points.

Kinds are not listed here: every installed distribution registers its own under the
entry-point group `afp_cosim.units` (cosim.kind), this one in pyproject.toml. A kind is loaded
(its module imported) only when a scenario or a command names it, so a scenario of signals and
FMUs never imports Exudyn, and a third-party kind needs no edit in cosim. Building a unit of a
scenario from its kind is cosim.scenario.preflight.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator, Mapping
from importlib.metadata import EntryPoint, entry_points

from cosim.kind import ENTRY_POINT_GROUP, KindError, UnitKind

__all__ = ["KINDS", "KindError", "kind_names", "load_kind", "owners_of_key"]


_FOUND: dict[tuple[str, ...], dict[str, EntryPoint]] = {}
NO_KINDS = (
    f"no unit kinds are registered in this Python environment (entry points "
    f"{ENTRY_POINT_GROUP!r}; the sources are importable but not installed, or installed before "
    "the kinds were entry points): run `make setup` or `pip install -e .` in the repository"
)


def _entry_points() -> dict[str, EntryPoint]:
    """The registered kinds, looked up once per search path (a lookup scans every installed
    distribution's metadata: ~10 ms)."""
    key = tuple(sys.path)
    if key not in _FOUND:
        _FOUND[key] = {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}
    return _FOUND[key]


def kind_names() -> list[str]:
    """Every registered kind, sorted (nothing is imported)."""
    return sorted(_entry_points())


def load_kind(name: str) -> UnitKind:
    """The UnitKind registered as `name`; KindError('kind') if there is none. An import error
    of an installed kind propagates (ImportError): the kind is registered but not usable."""
    ep = _entry_points().get(name)
    if ep is None:
        known = ", ".join(kind_names())
        if not known:
            raise KindError("kind", f"unknown kind {name!r}: {NO_KINDS}")
        raise KindError("kind", f"unknown kind {name!r}; expected one of: {known}")
    kind = ep.load()
    if not isinstance(kind, UnitKind):
        raise TypeError(f"entry point {ep.value} of kind {name!r} is not a cosim.kind.UnitKind")
    return kind


class _Kinds(Mapping[str, UnitKind]):
    """name -> UnitKind over the entry points; loads a kind when it is looked up."""

    def __getitem__(self, name: str) -> UnitKind:
        try:
            return load_kind(name)
        except KindError as e:
            raise KeyError(str(e)) from e

    def __contains__(self, name: object) -> bool:
        return name in _entry_points()

    def __iter__(self) -> Iterator[str]:
        return iter(kind_names())

    def __len__(self) -> int:
        return len(_entry_points())


KINDS: Mapping[str, UnitKind] = _Kinds()


def owners_of_key(key: str) -> list[str]:
    """The kinds that read unit key `key` (loads every kind that imports here)."""
    owners = []
    for name in kind_names():
        try:
            if key in load_kind(name).keys:
                owners.append(name)
        except ImportError:
            continue
    return owners
