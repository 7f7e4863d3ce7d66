"""One exception tree for the whole toolkit, so callers can catch at the depth they need.

CosimError                 anything the toolkit raises on purpose
+-- ScenarioError          a scenario file is wrong; lists every problem with its key path
+-- UnitError              a unit failed while running; names the unit, the time and the cause
+-- BuildError             an FMU (or its C code) could not be generated, compiled or packed
+-- LinkError              a link between partitions failed (lost peer, timeout)
"""

from __future__ import annotations

from dataclasses import dataclass


class CosimError(Exception):
    """Base of every error the toolkit raises on purpose."""


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a scenario: where (file and key path) and what was expected."""

    file: str
    path: str
    message: str

    def __str__(self) -> str:
        where = f"{self.file}: {self.path}" if self.path else self.file
        return f"{where}: {self.message}"


class ScenarioError(CosimError):
    """A scenario is invalid. Raised before anything runs, with ALL problems found.

    Examples: an unknown key, a wrong type, an unknown unit or port, a vector size mismatch,
    a bad duration ("3 parsecs"), a missing FMU file, a loop of connections without delay.
    """

    def __init__(self, problems: list[Problem]):
        self.problems = list(problems)
        lines = [f"{len(self.problems)} problem(s) in scenario:"]
        lines += [f"  - {p}" for p in self.problems]
        super().__init__("\n".join(lines))


class UnitError(CosimError):
    """A unit failed during a run. The unit is broken; the master stops and ends all units.

    Examples: an FMI function returned fmi2Error, an output became NaN, the Exudyn solver did
    not converge. `unit` is the unit's scenario name, `time_s` the simulation time of the step
    that failed, `cause` the original exception (also chained as __cause__).
    """

    def __init__(self, unit: str, time_s: float, cause: BaseException | str):
        self.unit = unit
        self.time_s = time_s
        self.cause = cause
        super().__init__(f"unit '{unit}' failed at t = {time_s:.9g} s: {cause}")


class BuildError(CosimError):
    """Code generation, compilation or packaging of an FMU failed (the compiler output is kept)."""


class LinkError(CosimError):
    """A link between partitions failed: peer lost, barrier timeout, malformed message."""
