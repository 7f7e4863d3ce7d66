"""Unit kinds a scenario can name: kind -> builder. Imports are lazy (python-can style), so a
scenario of signals and FMUs never imports Exudyn, and a missing optional part names itself.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from cosim.scenario.schema import UnitConfig
from cosim.unit import Unit


class KindError(ValueError):
    """A unit's kind-specific configuration is wrong; `key` is the config key at fault."""

    def __init__(self, key: str, message: str):
        self.key = key
        super().__init__(message)


@dataclass(frozen=True)
class Kind:
    summary: str
    build: Callable[[str, UnitConfig, Path], Unit]


def _class(module: str, name: str):
    return getattr(importlib.import_module(module), name)


def _with_options(module: str, cls: str) -> Callable[[str, UnitConfig, Path], Unit]:
    def build(name: str, cfg: UnitConfig, base: Path) -> Unit:
        klass = _class(module, cls)
        try:
            return klass(name, **cfg.options)
        except TypeError as e:
            raise KindError("options", f"bad options for {cfg.kind}: {e}") from e

    return build


def _controller(name: str, cfg: UnitConfig, base: Path) -> Unit:
    from controllers import registry
    from cosim.units.controller import ControllerUnit

    if not cfg.controller:
        known = ", ".join(registry.names())
        raise KindError("controller", f"kind controller needs `controller:` (one of {known})")
    try:
        factory = registry.factory(cfg.controller)
    except KeyError as e:
        raise KindError("controller", e.args[0]) from e
    try:
        step = factory(**cfg.build)
    except TypeError as e:
        raise KindError("build", f"bad build options for {cfg.controller}: {e}") from e
    return ControllerUnit(name, step, cfg.fmi)


def _fmu(name: str, cfg: UnitConfig, base: Path) -> Unit:
    if not cfg.path:
        raise KindError("path", "kind fmu needs `path:` to an .fmu file")
    path = (base / cfg.path).resolve()
    if not path.is_file():
        raise KindError("path", f"FMU file not found: {cfg.path} (looked at {path})")
    from cosim.units.fmu import FmuFileError, FmuUnit

    ft = True if cfg.feedthrough is None else cfg.feedthrough
    try:
        return FmuUnit(name, path, feedthrough=ft, **cfg.options)
    except FmuFileError as e:  # a broken archive, modelDescription or binary: the path's fault
        raise KindError("path", str(e)) from e


def _table(name: str, cfg: UnitConfig, base: Path) -> Unit:
    from cosim.units.signals import Table

    options = dict(cfg.options)
    file = options.pop("file", None)
    if not file:
        raise KindError("options", "kind table needs options.file (a CSV, time in column 1)")
    try:
        return Table(name, base / file, **options)
    except (OSError, ValueError, TypeError) as e:
        raise KindError("options", str(e)) from e


KINDS: dict[str, Kind] = {
    "controller": Kind("a registry controller exported as an FMU", _controller),
    "fmu": Kind("any FMI 2.0/3.0 co-simulation FMU file", _fmu),
    "serial_robot": Kind(
        "Fanuc M-20iA + AFP head (Exudyn)",
        _with_options("plant_exudyn.serial_robot", "SerialRobotUnit"),
    ),
    "parallel_robot": Kind(
        "6-RSS parallel robot + rotary stage + Y mandrel (Exudyn)",
        _with_options("plant_exudyn.parallel_robot", "ParallelRobotUnit"),
    ),
    "photogrammetry": Kind(
        "C-Track 780 dual-camera photogrammetry sensor",
        _with_options("plant_exudyn.sensor_unit", "PhotogrammetryUnit"),
    ),
    "sinusoid": Kind(
        "offset + amplitude sin(omega t + phase)", _with_options("cosim.units.signals", "Sinusoid")
    ),
    "fourier": Kind(
        "finite Fourier series of eq. 5.47", _with_options("cosim.units.signals", "FourierSeries")
    ),
    "constant": Kind("a held vector", _with_options("cosim.units.signals", "Constant")),
    "table": Kind("piecewise-linear CSV table", _table),
}


def build_unit(name: str, cfg: UnitConfig, base: Path) -> Unit:
    """Construct the unit of `cfg.kind`; KindError names the key that is wrong."""
    kind = KINDS.get(cfg.kind)
    if kind is None:
        raise KindError("kind", f"unknown kind {cfg.kind!r}; expected one of: {', '.join(KINDS)}")
    return kind.build(name, cfg, base)
