"""The unit kinds a scenario can name, found through entry points, and building one unit.

Kinds are not listed here: every installed distribution registers its own under the
entry-point group `afp_cosim.units` (cosim.kind), this one in pyproject.toml. A kind is loaded
(its module imported) only when a scenario or a command names it, so a scenario of signals and
FMUs never imports Exudyn, and a third-party kind needs no edit in cosim.

`build_unit` is the pre-flight of one unit, shared by `cosim validate` and `cosim run`: the
kind exists, the unit carries no key of another kind, its options pass the kind's schema (all
problems at once, full key paths), then the kind constructs it.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from importlib.metadata import EntryPoint, entry_points
from pathlib import Path

from cosim.kind import ENTRY_POINT_GROUP, KindError, UnitKind, UnitRequest
from cosim.scenario.options import convert_options
from cosim.scenario.schema import UnitConfig
from cosim.scenario.strict import Problems
from cosim.unit import Unit

# Unit keys some kinds read beyond kind/period/parameters/inputs/options (UnitConfig fields
# that are None unless the scenario gives them). A kind claims the ones it uses (UnitKind.keys).
KIND_KEYS = ("controller", "fmi", "build", "path", "feedthrough")

__all__ = ["KINDS", "KindError", "build_unit", "kind_names", "load_kind"]


def _entry_points() -> dict[str, EntryPoint]:
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def kind_names() -> list[str]:
    """Every registered kind, sorted (nothing is imported)."""
    return sorted(_entry_points())


def load_kind(name: str) -> UnitKind:
    """The UnitKind registered as `name`; KindError('kind') if there is none. An import error
    of an installed kind propagates (ImportError): the kind is registered but not usable."""
    ep = _entry_points().get(name)
    if ep is None:
        known = ", ".join(kind_names())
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


def build_unit(
    name: str, cfg: UnitConfig, base: Path, period_s: float, problems: Problems
) -> Unit | None:
    """Construct the unit `name` of `cfg.kind`, or None with every problem added under
    `units.<name>`. ImportError propagates (a registered kind whose module cannot load)."""
    where = f"units.{name}"
    try:
        kind = load_kind(cfg.kind)
    except KindError as e:
        problems.add(f"{where}.{e.key}", str(e))
        return None
    before = len(problems)
    keys = {}
    for key in KIND_KEYS:
        value = getattr(cfg, key)
        if value is None:
            continue
        if key in kind.keys:
            keys[key] = value
        else:
            problems.add(f"{where}.{key}", f"kind {cfg.kind} has no key {key!r}{_owners(key)}")
    options = convert_options(kind.options, cfg.options, f"{where}.options", problems)
    if len(problems) > before:
        return None
    if "path" in keys:  # a file the unit reads: inside the scenario's folders (SECURITY.md)
        resolved = problems.read_path(keys["path"], f"{where}.path")
        if resolved is None:
            return None
        keys["path"] = str(resolved)
    request = UnitRequest(name, options, base, period_s, keys, dict(cfg.parameters))
    try:
        return kind.build(request)
    except KindError as e:
        problems.add(f"{where}.{e.key}", str(e))
    except (ValueError, TypeError, OSError) as e:
        problems.add(f"{where}.options", str(e))
    return None


def _owners(key: str) -> str:
    owners = []
    for name in kind_names():
        try:
            if key in load_kind(name).keys:
                owners.append(name)
        except ImportError:
            continue
    return f" (a key of kind {', '.join(owners)})" if owners else ""
