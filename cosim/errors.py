"""One exception tree for the whole toolkit, so callers can catch at the depth they need.

CosimError                 anything the toolkit raises on purpose
+-- UsageError             a command-line argument is wrong (exit code 2)
+-- ScenarioError          a scenario file is wrong; lists every problem with its key path
+-- WiringError            a system cannot be built or run as given (unknown port, bad stop)
|   +-- PortError          no port of that name (also a LookupError)
|   +-- AlgebraicLoopError (cosim.algorithms.ordering) a loop of feedthrough units, no delay
+-- UnitError              a unit failed while running; names the unit, the time and the cause
+-- ObserverError          an observer failed (not a unit): names the observer, time, cause
|   +-- RecorderError      the results could not be written (disk full, file size limit)
+-- AnalysisError          a completed run's metrics or plots could not be made
+-- ResultsError           the results folder is unusable (locked by another run, unsafe name)
+-- RunStopped             the run was stopped from outside (SIGINT, SIGTERM): `signal` says how
+-- StopRequested          (cosim.unit) not a failure: a model asks the run to end (`terminated`)
+-- BuildError             an FMU (or its C code) could not be generated, compiled or packed
+-- LinkError              a link between partitions failed (`link_error`: protocol, setup)
|   +-- LinkTimeout        a value or an answer did not come in time (`link_timeout`)
|   +-- PeerLost           (cosim.links.exchange) a peer partition is gone (`peer_lost`)
+-- errors of the packages above the contract, on the same base: ReachError and
    MandrelFitError (afp_cell), LockstepError (plant_exudyn), LayoutError, NetworkConfigError
    and UnknownControllerError (controllers), PlanningError (planning)

Any other exception escaping the toolkit is a bug, and the CLI shows its traceback as such.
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
        if len(self.problems) == 1:  # one mistake, one line
            super().__init__(str(self.problems[0]))
            return
        lines = [f"{len(self.problems)} problem(s) in scenario:"]
        lines += [f"  - {p}" for p in self.problems]
        super().__init__("\n".join(lines))


class UsageError(CosimError):
    """A command-line argument is wrong: `--stop 2x`, an unknown variant, `--option x`."""


class WiringError(CosimError, ValueError):
    """A system cannot be built or run as given.

    Examples: a connection to an unknown port, a stop time a plant's period does not divide.
    """


class PortError(WiringError, LookupError):
    """No port of that name on a unit (the message lists the known ones)."""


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

    def __reduce__(self):  # across processes (comparison --jobs) the cause travels as its text
        return (type(self), (self.unit, self.time_s, str(self.cause)))


class ObserverError(CosimError):
    """An observer (recorder, progress, pacer) failed: the units are not to blame.

    `observer` names it, `time_s` is the instant it was observing, `cause` the original error.
    """

    def __init__(self, observer: str, time_s: float, cause: BaseException | str):
        self.observer = observer
        self.time_s = time_s
        self.cause = cause
        super().__init__(f"{observer} failed at t = {time_s:.9g} s: {cause}")


class RecorderError(ObserverError):
    """The results could not be written: disk full (ENOSPC), file size limit (EFBIG), I/O."""


class AnalysisError(CosimError):
    """The simulation completed but its metrics or plots could not be made (in the manifest)."""


class ResultsError(CosimError):
    """The results folder cannot be used: another run holds its lock, a name would escape it,
    a file in it is a symlink."""


class RunStopped(CosimError):
    """The run was stopped from outside by a signal. `status` is the manifest's final state
    for it, 'interrupted' (its `signal` field: SIGINT, SIGTERM or SIGHUP); `terminated` is
    kept for a model that asked to stop (cosim.unit.StopRequested), which is no error."""

    def __init__(self, status: str, signal_name: str):
        self.status = status
        self.signal_name = signal_name
        super().__init__(f"{status} by {signal_name}")


class BuildError(CosimError):
    """Code generation, compilation or packaging of an FMU failed (the compiler output is kept)."""


class LinkError(CosimError):
    """A link between partitions failed. `final_state` is the run's status for it: the
    subclasses PeerLost (`peer_lost`, cosim.links.exchange) and LinkTimeout (`link_timeout`)
    say what happened; anything else on the link (a malformed or unexpected message, a peer
    running another scenario, a session that cannot open) is `link_error`."""

    final_state = "link_error"


class LinkTimeout(LinkError):
    """A value, or a peer's answer, did not come within the link's `wait` while the peer was
    still there (alive but stuck, or running something else)."""

    final_state = "link_timeout"
