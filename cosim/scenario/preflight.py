"""The pre-flight of one unit, shared by `cosim validate` and `cosim run`: its kind exists, it
carries no key of another kind, its options (and the kind's keys that have a schema, such as a
controller's `build`) pass their schemas (every problem at once, with its full key path), then
the kind constructs it. Nothing is set up or run here.
"""

from __future__ import annotations

from pathlib import Path

from cosim.kind import KindError, UnitRequest
from cosim.scenario.options import convert_options
from cosim.scenario.schema import UnitConfig
from cosim.scenario.strict import Problems
from cosim.unit import Unit
from cosim.units.kinds import load_kind, owners_of_key

# Unit keys some kinds read beyond kind/period/parameters/inputs/options (UnitConfig fields
# that are None unless the scenario gives them). A kind claims the ones it uses (UnitKind.keys).
KIND_KEYS = ("controller", "fmi", "build", "path", "feedthrough")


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
            owners = ", ".join(owners_of_key(key))
            whose = f" (a key of kind {owners})" if owners else ""
            problems.add(f"{where}.{key}", f"kind {cfg.kind} has no key {key!r}{whose}")
    schemas = kind.key_schemas(keys) if kind.key_schemas else {}
    for key, schema in schemas.items():
        if key in keys:
            keys[key] = convert_options(schema, keys[key], f"{where}.{key}", problems)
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
