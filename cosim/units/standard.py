"""The unit kinds the orchestrator itself provides (registered in pyproject.toml like any
other): an FMU file, and the reference signal sources of cosim.units.signals.

Each kind is its options schema (what `units.<name>.options` may hold, checked before anything
runs and printed by `cosim describe KIND`) and a small build function.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

from cosim.kind import Bound, KindError, UnitKind, UnitRequest, option
from cosim.unit import Unit
from cosim.units.fmu import FmuFileError, FmuUnit
from cosim.units.signals import Constant, FourierSeries, Sinusoid, Table

Size = Annotated[int, Bound(ge=1)]


def _read_path(req: UnitRequest, given: str | Path) -> Path:
    """A file the scenario names, relative to the scenario's folder unless absolute."""
    path = Path(given)
    return path if path.is_absolute() else (req.base / path).resolve()


@dataclass(frozen=True)
class FmuOptions:
    logging_on: bool = option(
        False, "the FMU's debug log messages to the run log (warnings always)"
    )


def _fmu(req: UnitRequest) -> Unit:
    given = req.keys.get("path")
    if not given:
        raise KindError("path", "kind fmu needs `path:` to an .fmu file")
    path = _read_path(req, given)
    if not path.is_file():
        raise KindError("path", f"FMU file not found: {given} (looked at {path})")
    feedthrough = req.keys.get("feedthrough")  # None: per output port from ModelStructure
    ft = None if feedthrough is None else bool(feedthrough)
    try:
        return FmuUnit(req.name, path, feedthrough=ft, logging_on=req.options.logging_on)
    except FmuFileError as e:  # a broken archive, modelDescription or binary: the path's fault
        raise KindError("path", str(e)) from e


@dataclass(frozen=True)
class SignalOptions:
    size: Size = option(1, "number of components of y")
    unit: str = option("", "unit symbol of y, e.g. rad or N.m")


@dataclass(frozen=True)
class FourierOptions:
    size: Size = option(6, "number of components of y")
    harmonics: Annotated[int, Bound(ge=1)] = option(5, "harmonics N of eq. 5.47 per component")
    unit: str = option("", "unit symbol of y")


@dataclass(frozen=True)
class TableOptions:
    file: str = option(doc="CSV file: time (s) in column 1, one column per component")
    columns: list[str] | None = option(None, "the columns to use, by header name (default all)")
    start_input: bool = option(False, "a `start` input: time 0 is when it is raised (an event)")


def _table(req: UnitRequest) -> Unit:
    try:
        path = _read_path(req, req.options.file)
        return Table(req.name, path, req.options.columns, req.options.start_input)
    except (OSError, ValueError) as e:
        raise KindError("options.file", str(e)) from e


FMU = UnitKind(
    "any FMI 2.0/3.0 co-simulation FMU file (keys: path, feedthrough)",
    FmuOptions,
    _fmu,
    keys=("path", "feedthrough"),
)
SINUSOID = UnitKind(
    "offset + amplitude sin(omega t + phase)",
    SignalOptions,
    lambda req: Sinusoid(req.name, req.options.size, req.options.unit),
)
FOURIER = UnitKind(
    "finite Fourier series of eq. 5.47",
    FourierOptions,
    lambda req: FourierSeries(req.name, req.options.size, req.options.harmonics, req.options.unit),
)
CONSTANT = UnitKind(
    "a held vector",
    SignalOptions,
    lambda req: Constant(req.name, req.options.size, req.options.unit),
)
TABLE = UnitKind("piecewise-linear CSV table", TableOptions, _table)
