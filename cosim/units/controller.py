"""A registry controller as a unit: described from its StepFunction, run as its exported FMU.

Describing needs no compiler (so `cosim validate` is instant); the FMU is built (or taken from
the cache) at setup and then every call goes to the FMU through fmpy: the run uses exactly the
binary another tool would load.

Kind `controller` (`KIND`): keys `controller` (registry name), `fmi` (2 or 3) and `build` (the
factory's keyword options, checked in the pre-flight by the controller's schema,
controllers.build_options). The unit's period is the controller's sample period: it is passed
to the factory as `dt`, so the FMU's default `dt` is the period; a `parameters.dt` or
`build.dt` that says otherwise is a scenario error (two sources of truth for one period).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from controllers import registry
from controllers.build_options import given
from controllers.spec import StepFunction
from cosim.kind import KindError, NoOptions, UnitKind, UnitRequest
from cosim.unit import Unit, UnitDescription
from cosim.units.fmu import FmuUnit
from fmus.build import build_fmu


class ControllerUnit(Unit):
    """Lifecycle as cosim.unit; `fmu_path` is known after setup."""

    def __init__(self, name: str, step: StepFunction, fmi_version: int = 2):
        super().__init__(name)
        self.step = step
        self.fmi_version = fmi_version
        self.fmu_path: Path | None = None
        self._fmu: Unit | None = None

    def describe(self) -> UnitDescription:
        return UnitDescription(
            inputs=self.step.inputs,
            outputs=self.step.outputs,
            parameters=self.step.parameters,
            feedthrough=True,
            kind="controller",
            info={
                "controller": self.step.name,
                "fmi": self.fmi_version,
                "path": str(self.fmu_path) if self.fmu_path else "",  # known after setup
            },
        )

    @property
    def supports_state(self) -> bool:  # type: ignore[override]
        return True

    @property
    def fmu(self) -> Unit | None:
        """The FMU unit this unit delegates every call to (after setup): the native
        stepping kernel (cosim.units.fmu_kernel) steps it directly."""
        return self._fmu

    def _unit(self) -> Unit:
        if self._fmu is None:
            raise RuntimeError("controller unit used before setup")
        return self._fmu

    def setup(self, parameters: Mapping[str, np.ndarray], start_ns: int) -> None:
        self.fmu_path = build_fmu(self.step, self.fmi_version)
        self._fmu = FmuUnit(self.name, self.fmu_path, feedthrough=True)
        self._fmu.setup(parameters, start_ns)

    def set_inputs(self, values: Mapping[str, np.ndarray]) -> None:
        self._unit().set_inputs(values)

    def start(self) -> None:
        self._unit().start()

    def do_step(self, t_ns: int, dt_ns: int) -> None:
        self._unit().do_step(t_ns, dt_ns)

    def get_outputs(self) -> dict[str, np.ndarray]:
        return self._unit().get_outputs()

    def end(self) -> None:
        if self._fmu is not None:
            self._fmu.end()

    def save_state(self) -> Any:
        return self._unit().save_state()

    def restore_state(self, state: Any) -> None:
        self._unit().restore_state(state)


def _period_is_dt(req: UnitRequest, build: dict[str, Any]) -> None:
    """KindError if `parameters.dt` or `build.dt` contradicts the unit's period."""
    for key, value in (("parameters.dt", req.parameters.get("dt")), ("build.dt", build.get("dt"))):
        if value is None:
            continue
        given = np.asarray(value, dtype=float).ravel()
        if given.size != 1 or not math.isclose(float(given[0]), req.period_s, rel_tol=1e-9):
            shown = f"{given[0]:g}" if given.size == 1 else str(given.tolist())
            raise KindError(
                key,
                f"dt = {shown} s contradicts the unit's period ({req.period_s:g} s): the period "
                "is the controller's sample period; leave dt out or set `period:`",
            )


def _build(req: UnitRequest) -> Unit:
    name = req.keys.get("controller")
    if not name:
        known = ", ".join(registry.names())
        raise KindError("controller", f"kind controller needs `controller:` (one of {known})")
    if name not in registry.names():
        known = ", ".join(registry.names())
        raise KindError("controller", f"unknown controller {name!r}; known: {known}")
    build = given(req.keys.get("build"))  # converted by the controller's schema (pre-flight)
    _period_is_dt(req, build)
    build["dt"] = req.period_s
    try:
        step = registry.factory(name)(**build)
    except (ValueError, TypeError) as e:  # LayoutError, a bad window, an unknown keyword
        key = getattr(e, "key", None)  # a factory's own check may name the key under build
        where = f"build.{key}" if key else "build"
        raise KindError(where, f"bad build options for {name}: {e}") from e
    return ControllerUnit(req.name, step, int(req.keys.get("fmi") or 2))


def _key_schemas(keys: Mapping[str, Any]) -> dict[str, type]:
    """`build` is checked by the schema of the controller named (none if it is unknown: the
    build then reports the name)."""
    name = keys.get("controller")
    return {"build": registry.build_options(name)} if name in registry.names() else {}


KIND = UnitKind(
    summary="a registry controller exported as an FMU (keys: controller, fmi, build)",
    options=NoOptions,
    build=_build,
    keys=("controller", "fmi", "build"),
    key_schemas=_key_schemas,
)
