"""The schema of a controller's build options (scenario key `units.<name>.build`).

A factory takes two sorts of keyword options: its own (the AKF's window, the transformer's start
pose, an estimator's network, ...), declared as a small dataclass beside the factory, and
overrides of its parameter defaults, one per field of its parameter layout. `build_options`
joins both into one options dataclass in the format of a unit kind's options (cosim.kind), so
the same strict converter checks it (cosim.scenario.options) and `cosim validate` reports a
bad build option with its key path and what was expected before any factory runs:

    units.ctrl.build.hold_pose: expected a list (each a number) of 6 items, got [0, 0]

Every field defaults to None, which means "the factory's own default": `given(options)` is
the keyword dict to call the factory with. Objects that are no scenario data (a dynamics
model, robot parameters) stay factory arguments and are not part of the schema.
"""

from __future__ import annotations

import dataclasses
from typing import Annotated, Any, get_type_hints

from controllers.layout import Layout
from cosim.kind import Length, option


def parameter_type(size: int | None) -> Any:
    """A parameter override: one number (broadcast) or `size` numbers (any count if None)."""
    if size == 1:
        return float | None
    items = tuple[float, ...] if size is None else Annotated[tuple[float, ...], Length(size)]
    return float | items | None


def build_options(
    name: str, parameters: Layout | None = None, own: type | None = None, sized: bool = True
) -> type:
    """The build-options dataclass of controller `name`: the fields of `own` (defaults None),
    then one override per field of `parameters` not named by `own` (sizes checked if `sized`)."""
    fields: list[tuple[str, Any, Any]] = []
    if own is not None:
        hints = get_type_hints(own, include_extras=True)
        for d in dataclasses.fields(own):
            fields.append((d.name, hints[d.name] | None, option(None, d.metadata.get("doc", ""))))
    taken = {f[0] for f in fields}
    for p in parameters.fields if parameters is not None else ():
        if p.name in taken:
            continue
        unit = f" [{p.unit}]" if p.unit else ""
        doc = f"default of parameter {p.name}: {p.description}{unit}"
        fields.append((p.name, parameter_type(p.size if sized else None), option(None, doc)))
    return dataclasses.make_dataclass(f"{name}_build", fields, frozen=True)


def given(options: Any) -> dict[str, Any]:
    """The options that were given (not None), as factory keywords."""
    if options is None:
        return {}
    if isinstance(options, dict):
        return dict(options)
    return {
        f.name: getattr(options, f.name)
        for f in dataclasses.fields(options)
        if getattr(options, f.name) is not None
    }
