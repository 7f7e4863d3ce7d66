"""A registry controller as a unit: described from its StepFunction, run as its exported FMU.

Describing needs no compiler (so `cosim validate` is instant); the FMU is built (or taken from
the cache) at setup and then every call goes to the FMU through fmpy: the run uses exactly the
binary another tool would load.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from controllers.spec import StepFunction
from cosim.unit import Unit, UnitDescription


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

    def _unit(self) -> Unit:
        if self._fmu is None:
            raise RuntimeError("controller unit used before setup")
        return self._fmu

    def setup(self, parameters: Mapping[str, np.ndarray], start_ns: int) -> None:
        from cosim.units.fmu import FmuUnit
        from fmus.build import build_fmu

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
