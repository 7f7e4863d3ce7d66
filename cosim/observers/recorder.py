"""Records chosen outputs to a file in blocks of rows, so a crash leaves a readable file.

Each recorded instant is copied into preallocated column buffers, one per element type of the
ports (`cosim.unit.Port.dtype`: floats as float64, signed integers as int64, unsigned as
uint64, bools); a full block is written at once. BLOCK_ROWS = 512 rows, or whatever was
buffered after FLUSH_S = 1 s of wall time, whichever comes first, is one block: a hard kill
(SIGKILL, power loss) loses at most the rows of the block being filled, and the file never
ends inside a row. A write that fails (disk full, file size limit) stops the run with a
RecorderError naming the file; the rows written before stay readable. Non-finite float
values stop the run at their instant, naming the unit (that row is written first).

Two formats share the buffers: CSV (CsvRecorder, FMI cross-check style header
`time,<unit>.<port>[1],...`; floats as Python's shortest round-trip repr, integers exact,
bools as 0/1, time as exact decimal seconds; cosim.observers.csvtext), and NumPy .npy
(NpyRecorder, cosim.observers.npyfile). Two runs of the same scenario give byte-identical
files. Files are created with O_EXCL|O_NOFOLLOW: never following or overwriting a link.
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
from cosim.observers.csvtext import STORAGE, RowFormatter, format_time, kind_of
from cosim.portnames import element_names
from cosim.recording import TIME_FIELD, npy_header, record_dtype
from cosim.time import to_s

BLOCK_ROWS = 512
FLUSH_S = 1.0
FORMATS = ("csv", "npy")

_REASONS = {
    errno.ENOSPC: "disk full",
    errno.EFBIG: "file size limit reached",
    errno.EDQUOT: "disk quota exceeded",
}

__all__ = [
    "BLOCK_ROWS",
    "FLUSH_S",
    "CsvRecorder",
    "NpyRecorder",
    "Recorder",
    "format_time",
    "make_recorder",
]


class Recorder:
    """Observer copying `signals` [(unit, port)] every `period_ns` into typed block buffers;
    subclasses write a block (`_begin`, `_write_block`, `_end`)."""

    name = "recorder"

    def __init__(
        self,
        path: Path,
        signals: Sequence[tuple[str, str]],
        period_ns: int,
        block_rows: int = BLOCK_ROWS,
    ):
        self.path = Path(path)
        self.block_rows = block_rows
        self.signals = list(signals)
        self.period_ns = period_ns
        self.rows = 0  # rows handed to the operating system (complete rows on disk)
        self.ports: list[tuple[str, int, str]] = []  # (name, size, dtype) per signal
        self._next_ns = 0
        self._fd: int | None = None
        self._last_flush = 0.0
        self._t_ns = 0
        self._n = 0
        self._time = np.empty(0, dtype=np.int64)
        self._blocks: dict[str, np.ndarray] = {}
        self._fill: list = []  # (block, [reader]) per kind
        self._places: list[tuple[str, str, str, int, int]] = []  # (unit, port, kind, a, b)
        self._floats = np.empty((0, 0))
        self._zeros = np.empty(0)

    # -- layout ----------------------------------------------------------------------------
    def header(self, execution: Execution) -> list[str]:
        cols = ["time"]
        for unit, port in self.signals:
            size = execution.system.units[unit].description.output(port).size
            cols += element_names(f"{unit}.{port}", size)
        return cols

    def _layout(self, execution: Execution) -> None:
        """One (block_rows, columns) buffer per kind; each signal gets its columns in one."""
        widths: dict[str, int] = {}
        places = []
        for unit, port in self.signals:
            p = execution.system.units[unit].description.output(port)
            try:
                kind = kind_of(p.dtype)
            except (TypeError, ValueError) as e:
                raise RecorderError(f"recorder ({self.path})", 0.0, f"{unit}.{port}: {e}") from e
            self.ports.append((f"{unit}.{port}", p.size, p.dtype))
            first = widths.get(kind, 0)
            widths[kind] = first + p.size
            places.append((unit, port, kind, first, first + p.size))
        self._time = np.empty(self.block_rows, dtype=np.int64)
        rows = self.block_rows
        self._blocks = {k: np.zeros((rows, w), dtype=STORAGE[k]) for k, w in widths.items()}
        # per kind: its row buffer and the readers of its signals, in column order
        self._fill = [
            (self._blocks[kind], [execution.reader(u, p) for u, p, k, _, _ in places if k == kind])
            for kind in self._blocks
        ]
        self._places = places
        self._floats = self._blocks.get("float", np.empty((self.block_rows, 0)))
        self._zeros = np.zeros(self._floats.shape[1])

    # -- observer ----------------------------------------------------------------------------
    def start(self, execution: Execution) -> None:
        self._layout(execution)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
        try:
            self._fd = os.open(self.path, flags, 0o644)
        except OSError as e:
            raise self._error(e, "cannot create") from e
        self._begin(execution)
        self._next_ns = execution.start_ns
        self._last_flush = time.monotonic()

    def observe(self, t_ns: int, execution: Execution) -> None:
        """Record at the first instant on or after each grid point, and always at the stop."""
        if self._fd is None or (t_ns < self._next_ns and t_ns != execution.stop_ns):
            return
        self._t_ns = t_ns
        while self._next_ns <= t_ns:
            self._next_ns += self.period_ns
        k = self._n
        self._time[k] = t_ns
        for block, readers in self._fill:
            np.concatenate([read(t_ns) for read in readers], out=block[k], casting="same_kind")
        self._n = k + 1
        if not math.isfinite(self._floats[k] @ self._zeros):  # inf * 0 and nan * 0 are nan
            self._flush()
            self._report_non_finite(execution, k)
        if self._n == self.block_rows or time.monotonic() - self._last_flush > FLUSH_S:
            self._flush()

    def finish(self, execution: Execution, error: BaseException | None) -> None:
        fd, self._fd = self._fd, None
        if fd is None:
            return
        self._fd = fd
        try:
            self._flush()
            self._end()
        except RecorderError:
            if error is None:
                raise
        finally:
            self._fd = None
            os.close(fd)

    # -- writing -----------------------------------------------------------------------------
    def columns(self, n: int) -> list[tuple[str, np.ndarray]]:
        """(kind, (n, size) view) per recorded signal, time first, in recording order."""
        out = [("time", self._time[:n, None])]
        out += [(kind, self._blocks[kind][:n, a:b]) for _, _, kind, a, b in self._places]
        return out

    def _flush(self) -> None:
        if self._n:
            n, self._n = self._n, 0
            self._write_block(n)
            self._last_flush = time.monotonic()

    def _begin(self, execution: Execution) -> None:
        """Write what comes before the first row."""

    def _write_block(self, n: int) -> None:
        raise NotImplementedError

    def _end(self) -> None:
        """Complete the file after the last block."""

    def _write(self, data: bytes, rows: int, row_bytes: int | None = None) -> None:
        """Append `rows` complete rows. After a failed write the file is cut back to its last
        complete row, `rows` counts exactly the rows on disk, and RecorderError names why.
        Rows end with a newline (text) or are `row_bytes` long (binary)."""
        assert self._fd is not None
        start = os.lseek(self._fd, 0, os.SEEK_CUR)
        view, sent = memoryview(data), 0
        try:
            while sent < len(data):
                sent += os.write(self._fd, view[sent:])
        except OSError as e:
            if row_bytes is None:
                kept = data.rfind(b"\n", 0, sent) + 1
                whole = data[:kept].count(b"\n")
            else:
                whole = sent // row_bytes
                kept = whole * row_bytes
            if kept != sent:  # part of a row reached the file: cut it off again
                try:
                    os.ftruncate(self._fd, start + kept)
                    os.lseek(self._fd, start + kept, os.SEEK_SET)
                except OSError:
                    pass
            self.rows += whole if rows else 0
            raise self._error(e, "cannot write") from e
        self.rows += rows

    def _error(self, e: OSError, what: str) -> RecorderError:
        reason = _REASONS.get(e.errno or 0, e.strerror or str(e))
        return RecorderError(f"recorder ({self.path})", to_s(self._t_ns), f"{what}: {reason}")

    def _report_non_finite(self, execution: Execution, k: int) -> None:
        for unit, port, kind, a, b in self._places:
            if kind != "float":
                continue
            value = self._floats[k, a:b]
            bad = np.flatnonzero(~np.isfinite(value))
            if bad.size:
                execution.fail(unit, f"output {port}[{bad[0] + 1}] is {value[bad[0]]}")


class CsvRecorder(Recorder):
    """CSV text, the header first; every block is one write of complete lines."""

    _formatter: RowFormatter

    def _begin(self, execution: Execution) -> None:
        header = self.header(execution)
        self._formatter = RowFormatter(self.block_rows, len(header))
        self._write((",".join(header) + "\n").encode("ascii"), 0)

    def _write_block(self, n: int) -> None:
        self._write(self._formatter.format(self.columns(n), n), n)


class NpyRecorder(Recorder):
    """Records into `path` (.npy, layout in cosim.recording); each block is one write of
    whole records, then the header's row count is rewritten in place."""

    _dtype: np.dtype

    def _begin(self, execution: Execution) -> None:
        self._dtype = record_dtype(self.ports)
        self._write(npy_header(self._dtype, 0), 0)

    def _write_block(self, n: int) -> None:
        table = np.empty(n, dtype=self._dtype)
        columns = self.columns(n)
        table[TIME_FIELD] = columns[0][1][:, 0]
        for (name, _, _), (_, values) in zip(self.ports, columns[1:], strict=True):
            table[name] = values
        self._write(table.tobytes(), n, row_bytes=self._dtype.itemsize)
        assert self._fd is not None
        os.pwrite(self._fd, npy_header(self._dtype, self.rows), 0)


def make_recorder(
    fmt: str, folder: Path, signals: Sequence[tuple[str, str]], period_ns: int
) -> Recorder:
    """The recorder of a results format ('csv' -> timeseries.csv, 'npy' -> timeseries.npy)."""
    if fmt == "csv":
        return CsvRecorder(folder / "timeseries.csv", signals, period_ns)
    if fmt == "npy":
        return NpyRecorder(folder / "timeseries.npy", signals, period_ns)
    raise ValueError(f"unknown results format {fmt!r} (known: {', '.join(FORMATS)})")
