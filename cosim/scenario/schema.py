"""The scenario schema: one dataclass per section, a comment on every field.

Loading is strict (cosim.scenario.strict): unknown keys, wrong types and bad durations are
errors naming the file and the key path. Types used here that the loader understands:
str, int, float, bool, Duration (number = seconds, or '1 ms'), Value (number or list of
numbers), InputPath (a file the scenario reads), list[...], tuple[..., ...] (a list, kept as a
tuple), dict[str, ...], Optional, Literal and nested dataclasses. The metric and plot sections
are cosim.analysis_specs' MetricSpec and PlotSpec themselves: the analysis reads what the schema
checked. A dataclass's `check(path, problems,
clean)` holds the rules that span fields; a new section (dataclass + field on Scenario) needs
nothing else.

Names: unit names are ASCII identifiers (they appear in `unit.port` and CSV headers); the
scenario, metric, plot and variant names become file or folder names, so they are
`SAFE_NAME`: ASCII letters, digits, `_ . + -`, starting with a letter or digit, at most 64
characters (no `/`, no `..`, no absolute path: nothing can name a file outside the results
folder). Durations are 0 .. 1e6 s (cosim.scenario.strict).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any, Literal, NewType

from cosim.analysis_specs import MetricSpec, PlotSpec
from cosim.time import Duration

Value = NewType("Value", tuple)  # a number or a list of numbers -> tuple[float, ...]
InputPath = NewType("InputPath", str)  # a file read by the scenario -> its absolute path

SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,63}", re.ASCII)
UNIT_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}", re.ASCII)
# options whose value is a file the unit reads: checked and resolved like InputPath
PATH_OPTION = re.compile(r"(file|path|.*_file|.*_path)", re.ASCII)


def name_problem(name: object, pattern: re.Pattern = SAFE_NAME) -> str | None:
    """Why `name` is not a usable name (None if it is)."""
    if isinstance(name, str) and pattern.fullmatch(name):
        return None
    from cosim.units.reading import shown

    text = shown(name) if isinstance(name, str) else repr(name)
    if pattern is UNIT_NAME:
        return f"unit name {text} must be an ASCII identifier (letters, digits, _; at most 64)"
    return (
        f"name {text} must be 1-64 ASCII letters, digits or _ . + -, starting with a letter or "
        "digit (it names a file or folder)"
    )


def safe_stem(stem: str) -> str:
    """A default scenario name from a file name: unsafe characters become '_'."""
    name = re.sub(r"[^A-Za-z0-9_.+-]", "_", stem, flags=re.ASCII).lstrip("._+-")[:64]
    return name or "scenario"


@dataclass
class TimeConfig:
    start: Duration = Duration(0)  # simulation start time
    stop: Duration = Duration(1_000_000_000)  # simulation stop time
    step: Duration = Duration(1_000_000)  # base step: the default period of every unit


@dataclass
class UnitConfig:
    kind: str = ""  # what runs it: controller, fmu, serial_robot, sinusoid, fourier, ...
    period: Duration | None = None  # step period; default time.step
    controller: str | None = None  # kind controller: registry name (`cosim list`)
    fmi: Literal[2, 3] | None = None  # kind controller: FMI version of the FMU (default 2)
    path: str | None = None  # kind fmu: the .fmu (relative to the file that names it; read_path)
    build: dict[str, Any] | None = None  # kind controller: build-time options of its factory
    options: dict[str, Any] = field(default_factory=dict)  # the kind's options (its schema)
    parameters: dict[str, Value] = field(default_factory=dict)  # parameter values
    inputs: dict[str, Value] = field(default_factory=dict)  # held values of unconnected inputs
    feedthrough: bool | None = None  # kind fmu: override the output timing (see cosim.unit)

    def check(self, path: str, problems: Any, clean: bool) -> None:
        """Options that name a file (`file`, `*_path`, ...) are read paths: resolved, confined.

        `problems` is a cosim.scenario.strict.Problems (not imported: strict imports us)."""
        for key, value in list(self.options.items()):
            if isinstance(key, str) and PATH_OPTION.fullmatch(key) and isinstance(value, str):
                resolved = problems.read_path(value, f"{path}.options.{key}")
                if resolved is not None:
                    self.options[key] = str(resolved)


@dataclass
class ConnectionConfig:
    src: str = ""  # "unit.port" (an output)
    dst: str = ""  # "unit.port" (an input)
    delay: bool = False  # read the value from before the instant (breaks a loop on purpose)


@dataclass
class RecordConfig:
    period: Duration | None = None  # recording period; default time.step
    signals: list[str] | None = None  # "unit.port" outputs; default every output of every unit
    format: Literal["csv", "npy"] = "csv"  # timeseries.csv, or timeseries.npy (binary, typed)


@dataclass
class CompareConfig:
    variants: dict[str, dict[str, Any]] = field(default_factory=dict)  # name -> overrides
    tables: list[str] = field(default_factory=list)  # metric names tabulated across variants
    plots: list[str] = field(default_factory=list)  # plot names overlaid across variants

    def check(self, path: str, problems: Any, clean: bool) -> None:
        for name in self.variants:
            message = name_problem(name)
            if message:
                problems.add(f"{path}.variants.{name}", message)


@dataclass
class Scenario:
    name: str = ""  # results go to results/<name>/
    description: str = ""
    extends: str | None = None  # another scenario file this one overrides (deep merge)
    seed: int = 0  # base seed; units with a `seed` parameter derive theirs from it
    time: TimeConfig = field(default_factory=TimeConfig)
    units: dict[str, UnitConfig] = field(default_factory=dict)
    connections: list[str | ConnectionConfig] = field(default_factory=list)  # "a.y -> b.u"
    record: RecordConfig = field(default_factory=RecordConfig)
    metrics: dict[str, MetricSpec] = field(default_factory=dict)  # cosim.analysis_specs
    plots: dict[str, PlotSpec] = field(default_factory=dict)
    compare: CompareConfig | None = None  # run variants and compare them (cosim.compare)
    partitions: dict[str, list[str]] = field(default_factory=dict)  # computer -> its units
    link: dict[str, Any] | None = None  # how partitions reach each other (checked in
    # cosim.scenario.partitions, with key paths)
    events: dict[str, Any] = field(default_factory=dict)  # name -> condition or time
    # (checked in cosim.scenario.events)

    def check(self, path: str, problems: Any, clean: bool) -> None:
        """Names that become files and folders."""
        if self.name:
            message = name_problem(self.name)
            if message:
                problems.add("name", message)
        sections = (("units", UNIT_NAME), ("metrics", SAFE_NAME), ("plots", SAFE_NAME))
        for section, pattern in sections:
            for key in getattr(self, section):
                message = name_problem(key, pattern)
                if message:
                    problems.add(f"{section}.{key}", message)
