"""Records chosen outputs to a CSV file, incrementally, so a crash leaves a readable file.

Header `time,<unit>.<port>[1],...` (FMI cross-check style; scalars without index). Values are
written with Python's shortest round-trip repr, so a CSV read back is bit-identical and two runs
of the same scenario give byte-identical files. Rows are buffered (512 rows or 1 s) and written
as whole rows with one `os.write` of complete lines each, so the file never ends mid-row when
the process dies between writes; a hard kill (SIGKILL, power loss) loses at most the rows
buffered since the last write: 512 rows or 1 s of wall time, whichever came first. A write that
fails (disk full, file size limit) stops the run with a RecorderError naming the file; the rows
written before stay readable. Non-finite values stop the run, naming the unit.

The file is created with O_EXCL|O_NOFOLLOW: it never follows or overwrites a pre-placed link.
"""

from __future__ import annotations

import errno
import math
import os
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from cosim.errors import RecorderError
from cosim.execution import Execution
from cosim.portnames import element_names
from cosim.time import NS_PER_S, to_s

FLUSH_ROWS = 512
FLUSH_S = 1.0

_REASONS = {
    errno.ENOSPC: "disk full",
    errno.EFBIG: "file size limit reached",
    errno.EDQUOT: "disk quota exceeded",
}


def format_time(t_ns: int) -> str:
    """Exact decimal seconds from integer nanoseconds ('0.034483', '2')."""
    sign = "-" if t_ns < 0 else ""
    whole, frac = divmod(abs(t_ns), NS_PER_S)
    text = f"{whole}.{frac:09d}".rstrip("0").rstrip(".")
    return sign + text


class CsvRecorder:
    """Observer writing `signals` [(unit, port)] every `period_ns` to `path`."""

    name = "recorder"

    def __init__(self, path: Path, signals: Sequence[tuple[str, str]], period_ns: int):
        self.path = Path(path)
        self.signals = list(signals)
        self.period_ns = period_ns
        self.rows = 0  # rows handed to the operating system (complete lines on disk)
        self._next_ns = 0
        self._fd: int | None = None
        self._lines: list[str] = []
        self._last_flush = 0.0
        self._t_ns = 0

    def header(self, execution: Execution) -> list[str]:
        cols = ["time"]
        for unit, port in self.signals:
            size = execution.system.units[unit].description.output(port).size
            cols += element_names(f"{unit}.{port}", size)
        return cols

    def start(self, execution: Execution) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
        try:
            self._fd = os.open(self.path, flags, 0o644)
        except OSError as e:
            raise self._error(e, "cannot create") from e
        self._lines.append(",".join(self.header(execution)))
        self._write(count_rows=False)
        self._next_ns = execution.start_ns
        self._last_flush = time.monotonic()

    def observe(self, t_ns: int, execution: Execution) -> None:
        """Record at the first instant on or after each grid point, and always at the stop."""
        if self._fd is None or (t_ns < self._next_ns and t_ns != execution.stop_ns):
            return
        self._t_ns = t_ns
        while self._next_ns <= t_ns:
            self._next_ns += self.period_ns
        parts = [execution.value(u, p) for u, p in self.signals]
        row = np.concatenate(parts).tolist() if parts else []
        fields = [format_time(t_ns), *map(repr, row)]
        self._lines.append(",".join(fields))
        if not all(map(math.isfinite, row)):
            self._flush()
            self._report_non_finite(execution, parts)
        if len(self._lines) >= FLUSH_ROWS or time.monotonic() - self._last_flush > FLUSH_S:
            self._flush()

    def _flush(self) -> None:
        """Write the buffered rows as complete lines."""
        if self._lines:
            self._write(count_rows=True)
            self._last_flush = time.monotonic()

    def _write(self, count_rows: bool) -> None:
        """One chunk of complete lines; after a failed write the file is cut back to its last
        complete line, `rows` counts exactly the rows on disk, and RecorderError names why."""
        assert self._fd is not None
        data = ("\n".join(self._lines) + "\n").encode("ascii")
        n = len(self._lines)
        self._lines.clear()
        start = os.lseek(self._fd, 0, os.SEEK_CUR)
        view, sent = memoryview(data), 0
        try:
            while sent < len(data):
                sent += os.write(self._fd, view[sent:])
        except OSError as e:
            kept = data.rfind(b"\n", 0, sent) + 1
            if kept != sent:  # part of a row reached the file: cut it off again
                try:
                    os.ftruncate(self._fd, start + kept)
                    os.lseek(self._fd, start + kept, os.SEEK_SET)
                except OSError:
                    pass
            if count_rows:
                self.rows += data[:kept].count(b"\n")
            raise self._error(e, "cannot write") from e
        if count_rows:
            self.rows += n

    def _error(self, e: OSError, what: str) -> RecorderError:
        reason = _REASONS.get(e.errno or 0, e.strerror or str(e))
        return RecorderError(f"recorder ({self.path})", to_s(self._t_ns), f"{what}: {reason}")

    def _report_non_finite(self, execution: Execution, parts: list[np.ndarray]) -> None:
        for (unit, port), value in zip(self.signals, parts, strict=True):
            bad = np.flatnonzero(~np.isfinite(value))
            if bad.size:
                execution.fail(unit, f"output {port}[{bad[0] + 1}] is {value[bad[0]]}")

    def finish(self, execution: Execution, error: BaseException | None) -> None:
        fd, self._fd = self._fd, None
        if fd is None:
            return
        self._fd = fd
        try:
            self._flush()
        except RecorderError:
            if error is None:
                raise
        finally:
            self._fd = None
            os.close(fd)
