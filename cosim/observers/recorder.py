"""Records chosen outputs to a CSV file, incrementally, so a crash leaves a readable file.

Header `time,<unit>.<port>[1],...` (FMI cross-check style; scalars without index). Values are
written with Python's shortest round-trip repr, so a CSV read back is bit-identical and two runs
of the same scenario give byte-identical files. Rows are buffered (512 rows or 1 s) and always
written out when the run ends, also after a failure. Non-finite values stop the run, naming
the unit.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

import numpy as np

from cosim.execution import Execution
from cosim.time import NS_PER_S


def format_time(t_ns: int) -> str:
    """Exact decimal seconds from integer nanoseconds ('0.034483', '2')."""
    sign = "-" if t_ns < 0 else ""
    whole, frac = divmod(abs(t_ns), NS_PER_S)
    text = f"{whole}.{frac:09d}".rstrip("0").rstrip(".")
    return sign + text


class CsvRecorder:
    """Observer writing `signals` [(unit, port)] every `period_ns` to `path`."""

    def __init__(self, path: Path, signals: Sequence[tuple[str, str]], period_ns: int):
        self.path = Path(path)
        self.signals = list(signals)
        self.period_ns = period_ns
        self.rows = 0
        self._next_ns = 0
        self._file: TextIO | None = None
        self._lines: list[str] = []
        self._last_flush = 0.0

    def header(self, execution: Execution) -> list[str]:
        cols = ["time"]
        for unit, port in self.signals:
            size = execution.system.units[unit].description.output(port).size
            base = f"{unit}.{port}"
            cols += [base] if size == 1 else [f"{base}[{i}]" for i in range(1, size + 1)]
        return cols

    def start(self, execution: Execution) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "w", encoding="ascii", newline="\n")  # noqa: SIM115
        self._file.write(",".join(self.header(execution)) + "\n")
        self._next_ns = execution.start_ns
        self._last_flush = time.monotonic()

    def observe(self, t_ns: int, execution: Execution) -> None:
        """Record at the first instant on or after each grid point, and always at the stop."""
        if self._file is None or (t_ns < self._next_ns and t_ns != execution.stop_ns):
            return
        while self._next_ns <= t_ns:
            self._next_ns += self.period_ns
        parts = [execution.value(u, p) for u, p in self.signals]
        row = np.concatenate(parts).tolist() if parts else []
        self._lines.append(format_time(t_ns) + "," + ",".join(map(repr, row)))
        self.rows += 1
        if not all(map(math.isfinite, row)):
            self._flush()
            self._report_non_finite(execution, parts)
        if len(self._lines) >= 512 or time.monotonic() - self._last_flush > 1.0:
            self._flush()

    def _flush(self) -> None:
        """Write the buffered rows (few large writes instead of one per row)."""
        if not self._lines or self._file is None:
            return
        self._file.write("\n".join(self._lines) + "\n")
        self._lines.clear()
        now = time.monotonic()
        if now - self._last_flush > 1.0:
            self._file.flush()  # a crash or a kill leaves at most ~1 s of rows unwritten
            self._last_flush = now

    def _report_non_finite(self, execution: Execution, parts: list[np.ndarray]) -> None:
        for (unit, port), value in zip(self.signals, parts, strict=True):
            bad = np.flatnonzero(~np.isfinite(value))
            if bad.size:
                execution.fail(unit, f"output {port}[{bad[0] + 1}] is {value[bad[0]]}")

    def finish(self, execution: Execution, error: BaseException | None) -> None:
        if self._file is not None:
            self._flush()
            self._file.close()
            self._file = None
