"""Real-time pacing for hardware in the loop: hold the simulation to the wall clock.

At every instant t the pacer waits until wall time start + (t - t0) / factor. An instant reached
later than that is an overrun; the statistics (count, worst and mean lateness) go to the
manifest. Pacing never changes the numbers: it only waits.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from cosim.execution import Execution
from cosim.time import to_s


@dataclass
class OverrunStats:
    instants: int = 0
    overruns: int = 0
    worst_s: float = 0.0
    total_late_s: float = 0.0
    tolerance_s: float = 0.0

    def as_dict(self) -> dict:
        mean = self.total_late_s / self.overruns if self.overruns else 0.0
        return {
            "instants": self.instants,
            "overruns": self.overruns,
            "worst_lateness_s": self.worst_s,
            "mean_lateness_s": mean,
            "tolerance_s": self.tolerance_s,
        }


@dataclass
class RealTimePacer:
    """Observer: `factor` 1.0 = real time, 2.0 = twice as fast as real time."""

    factor: float = 1.0
    tolerance_s: float = 0.5e-3  # lateness below this is jitter, not an overrun
    stats: OverrunStats = field(default_factory=OverrunStats)
    _wall0: float = 0.0
    _t0: int = 0

    def __post_init__(self) -> None:
        if not self.factor > 0:
            raise ValueError(f"real-time factor must be > 0, got {self.factor}")
        self.stats.tolerance_s = self.tolerance_s

    def start(self, execution: Execution) -> None:
        self._wall0, self._t0 = time.perf_counter(), execution.start_ns

    def observe(self, t_ns: int, execution: Execution) -> None:
        due = self._wall0 + to_s(t_ns - self._t0) / self.factor
        late = time.perf_counter() - due
        self.stats.instants += 1
        if late < 0:
            time.sleep(-late)
        elif late > self.tolerance_s:
            self.stats.overruns += 1
            self.stats.total_late_s += late
            self.stats.worst_s = max(self.stats.worst_s, late)

    def finish(self, execution: Execution, error: BaseException | None) -> None:
        pass
