"""A recorded run in memory, and the time-series files a results folder holds (CSV or .npy).

The CSV layout is the FMI cross-check style the recorder writes: a header
``time,<unit>.<port>[1],...,<unit>.<port>[n],...`` (vector ports expanded with 1-based
indices, scalar ports as ``unit.port``), then one row per recorded instant, time in seconds.
A run that crashed leaves a partial file whose last line may be cut mid-way; the recorder ends
every complete row with a newline, so an unterminated last line is incomplete and dropped.

The binary layout (timeseries.npy) is one NumPy .npy file of records. Why .npy: NumPy is
already the toolkit's array library, so it costs no dependency (Arrow/Parquet would add a
large one for one table); any NumPy reads it (`np.load`), it maps into memory for long runs,
and each port keeps its own type (an Int64 stays an integer). Fields: `time_ns` (int64, the
exact instant), then one per signal named ``unit.port``, of the port's dtype and shape
(size,). The header is padded to a fixed length and its row count rewritten in place after
every block (data first): after a crash the file holds whole blocks and `read_npy` reads every
whole record there. Both readers give the same Recording, bit for bit (float64 values; the
time in seconds is the int64 nanoseconds divided by 1e9, which is what the CSV text reads as).
"""

from __future__ import annotations

import ast
import csv
import io
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim.errors import CosimError
from cosim.portnames import element_names, group_names

# Recorded instants are integer nanoseconds (cosim.time); two times closer than half a
# nanosecond are the same instant, so window bounds are compared with this tolerance.
TIME_TOLERANCE_S = 0.5e-9


class UnknownSignalError(CosimError, LookupError):
    """A signal name that is not in the recording (the message lists the known ones)."""


class CsvFormatError(CosimError, ValueError):
    """A time-series file that is not in the recorder's layout (names the file and line)."""


class NpyFormatError(CosimError, ValueError):
    """A .npy file that is not a recording (names the file)."""


NPY_MAGIC = b"\x93NUMPY"
TIME_FIELD = "time_ns"
_ROWS_WIDTH = 20  # digits the row count of a .npy header may grow to


@dataclass
class Recording:
    """Recorded time series: `time` (n,) in seconds and `signals` "unit.port" -> (n, size)
    of floats; `texts` holds the text and bytes ports (FMI String, Binary) as (n, size)
    object arrays of str / bytes, apart: analyses work on numbers."""

    time: np.ndarray
    signals: dict[str, np.ndarray]
    texts: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.time = np.asarray(self.time, dtype=float).reshape(-1)
        n = self.time.size
        checked: dict[str, np.ndarray] = {}
        for name, values in self.signals.items():
            array = np.asarray(values, dtype=float)
            if array.ndim == 1:
                array = array.reshape(-1, 1)
            if array.ndim != 2 or array.shape[0] != n:
                raise ValueError(
                    f"signal {name!r} has shape {array.shape}, expected ({n}, size) "
                    "to match the time vector"
                )
            checked[name] = array
        self.signals = checked

    def __len__(self) -> int:
        return int(self.time.size)

    @property
    def names(self) -> list[str]:
        """Signal names in recording order."""
        return list(self.signals)

    def signal(self, name: str) -> np.ndarray:
        """The (n, size) array of one signal; unknown names list the known ones."""
        try:
            return self.signals[name]
        except KeyError:
            known = ", ".join(self.signals) or "none"
            raise UnknownSignalError(f"unknown signal {name!r} (known: {known})") from None

    def window(self, start: float, stop: float | None = None) -> Recording:
        """The rows with start <= t <= stop (stop None: to the end), bounds inclusive."""
        mask = self.time >= start - TIME_TOLERANCE_S
        if stop is not None:
            mask &= self.time <= stop + TIME_TOLERANCE_S
        return Recording(self.time[mask], {k: v[mask] for k, v in self.signals.items()})

    def evaluate(self, expression: str) -> np.ndarray:
        """A signal ``"unit.port"`` or a difference ``"unit.port - unit.port"`` as (n, size)."""
        left, sep, right = expression.partition(" - ")
        if not sep:
            return self.signal(expression.strip())
        return difference(self, left.strip(), right.strip())


def difference(rec: Recording, signal: str, minus: str) -> np.ndarray:
    """signal - minus, both of the same size (ValueError otherwise)."""
    a, b = rec.signal(signal), rec.signal(minus)
    if a.shape[1] != b.shape[1]:
        raise ValueError(
            f"size mismatch: {signal!r} has {a.shape[1]} components, {minus!r} has {b.shape[1]}"
        )
    return a - b


def column_names(name: str, size: int) -> list[str]:
    """CSV columns of a port: ("robot.q", 6) -> robot.q[1]..robot.q[6]; size 1 -> [name]."""
    return element_names(name, size)


def parse_header(columns: list[str]) -> list[tuple[str, int]]:
    """Header columns after ``time`` -> [(signal name, size)], checking indices run 1..n."""
    return group_names(columns)


def read_csv(path: str | Path) -> Recording:
    """Read a recorded time series; an incomplete (unterminated) last line is dropped.

    Raises CsvFormatError if the header does not start with ``time``, if its columns are malformed,
    or if a complete row has the wrong number of fields or a field that is not a number.
    """
    text = Path(path).read_text(encoding="utf-8")
    lines = text.split("\n")
    # The final element is "" for a newline-terminated file, or the cut-off last row.
    lines = lines[:-1]
    if not lines:
        raise CsvFormatError(f"{path}: no complete header line")
    header = next(csv.reader(io.StringIO(lines[0])))
    header = [h.strip() for h in header]
    if not header or header[0] != "time":
        raise CsvFormatError(f"{path}: first column must be 'time', got {header[:1]}")
    try:
        groups = parse_header(header[1:])
    except ValueError as e:
        raise CsvFormatError(f"{path}: {e}") from None
    rows = [line for line in lines[1:] if line.strip()]
    if rows and ('"' in rows[0] or ",0x" in rows[0]):
        return _read_with_texts(path, rows, groups, len(header))
    data = _parse_rows(path, rows, len(header))
    signals: dict[str, np.ndarray] = {}
    col = 1
    for name, size in groups:
        signals[name] = data[:, col : col + size]
        col += size
    return Recording(data[:, 0].copy(), signals)


def quote_text(value: str) -> str:
    """A text field: quoted, `"` doubled, backslash / CR / LF escaped (module docstring)."""
    escaped = value.replace("\\", "\\\\").replace("\r", "\\r").replace("\n", "\\n")
    return '"' + escaped.replace('"', '""') + '"'


def unquote_text(field: str) -> str:
    """The text of a field written by quote_text."""
    inner = field[1:-1].replace('""', '"')
    out, k = [], 0
    while k < len(inner):
        c = inner[k]
        if c == "\\" and k + 1 < len(inner):
            out.append({"n": "\n", "r": "\r"}.get(inner[k + 1], inner[k + 1]))
            k += 2
        else:
            out.append(c)
            k += 1
    return "".join(out)


def _split(line: str) -> list[tuple[str, bool]]:
    """The fields of a row, each with whether it was quoted (a text field)."""
    fields, k, n = [], 0, len(line)
    while k <= n:
        if k < n and line[k] == '"':
            j = k + 1
            while True:
                j = line.find('"', j)
                if j < 0:
                    raise ValueError("unterminated quoted field")
                if j + 1 < n and line[j + 1] == '"':
                    j += 2
                    continue
                break
            fields.append((line[k : j + 1], True))
            k = j + 2
        else:
            j = line.find(",", k)
            j = n if j < 0 else j
            fields.append((line[k:j], False))
            k = j + 1
    return fields


def _read_with_texts(path, rows: list[str], groups, width: int) -> Recording:
    """Rows holding text ("...") or bytes (0x..) fields (cosim.observers.csvtext's layout)."""
    table: list[list[object]] = []
    for k, line in enumerate(rows):
        try:
            fields = _split(line)
            if len(fields) != width:
                raise ValueError(f"{len(fields)} fields, expected {width}")
            table.append([
                unquote_text(f) if quoted
                else bytes.fromhex(f[2:]) if f.startswith("0x")
                else float(f)
                for f, quoted in fields
            ])  # fmt: skip
        except ValueError as exc:
            raise CsvFormatError(f"{path}: line {k + 2}: {exc}") from None
    data = np.array(table, dtype=object).reshape(len(rows), width)
    signals, texts, col = {}, {}, 1
    for name, size in groups:
        block = data[:, col : col + size]
        if len(rows) and isinstance(block[0, 0], str | bytes):
            texts[name] = block
        else:
            signals[name] = block.astype(float)
        col += size
    return Recording(data[:, 0].astype(float), signals, texts)


def _parse_rows(path: str | Path, rows: list[str], width: int) -> np.ndarray:
    if not rows:
        return np.empty((0, width))
    try:  # numpy's C parser; on failure the loop below finds and names the bad line
        data = np.loadtxt(rows, delimiter=",", ndmin=2, dtype=float)
        if data.shape == (len(rows), width):
            return data
    except ValueError:
        pass
    data = np.empty((len(rows), width))
    for k, line in enumerate(rows):
        fields = line.split(",")
        if len(fields) != width:
            raise CsvFormatError(f"{path}: line {k + 2} has {len(fields)} fields, expected {width}")
        try:
            data[k] = [float(f) for f in fields]
        except ValueError as exc:
            raise CsvFormatError(f"{path}: line {k + 2}: {exc}") from None
    return data


def write_csv(rec: Recording, path: str | Path) -> Path:
    """Write a recording in the same layout (``%.17g``: floats round-trip exactly)."""
    path = Path(path)
    header = ["time"]
    for name, values in rec.signals.items():
        header += column_names(name, values.shape[1])
    table = np.column_stack([rec.time, *rec.signals.values()]) if len(rec) else None
    with path.open("w", encoding="utf-8", newline="") as f:
        f.write(",".join(header) + "\n")
        if table is not None:
            np.savetxt(f, table, fmt="%.17g", delimiter=",")
    return path


def record_dtype(ports: list[tuple[str, int, str]]) -> np.dtype:
    """The .npy record of one row: time_ns, then each (name, size, dtype) signal."""
    fields: list[tuple] = [(TIME_FIELD, "<i8")]
    fields += [(name, np.dtype(dtype).newbyteorder("<"), (size,)) for name, size, dtype in ports]
    return np.dtype(fields)


def npy_header(dtype: np.dtype, rows: int) -> bytes:
    """The .npy header of `rows` records, of the same length whatever `rows` is."""
    descr = np.lib.format.dtype_to_descr(dtype)

    def text(n: str) -> str:
        return f"{{'descr': {descr!r}, 'fortran_order': False, 'shape': ({n},), }}"

    longest = len(text("9" * _ROWS_WIDTH)) + 1
    version, prefix = ((1, 0), 10) if longest + 10 + 64 < 65536 else ((2, 0), 12)
    total = -(-(prefix + longest) // 64) * 64  # aligned to 64 bytes, as NumPy writes it
    body = text(str(rows)).ljust(total - prefix - 1) + "\n"
    size = len(body).to_bytes(2 if version == (1, 0) else 4, "little")
    return NPY_MAGIC + bytes(version) + size + body.encode("latin1")


def read_npy_table(path: str | Path) -> np.ndarray:
    """The records of a recorded .npy file: every whole record on disk (NpyFormatError if
    it is not one)."""
    path = Path(path)
    with path.open("rb") as f:
        start = f.read(8)
        if len(start) < 8 or start[:6] != NPY_MAGIC or start[6] not in (1, 2):
            raise NpyFormatError(f"{path}: not a .npy file")
        width = 2 if start[6] == 1 else 4
        size = int.from_bytes(f.read(width), "little")
        text = f.read(size).decode("latin1")
        try:
            meta = ast.literal_eval(text)
            dtype = np.dtype(np.lib.format.descr_to_dtype(meta["descr"]))
        except (ValueError, SyntaxError, KeyError, TypeError) as e:
            raise NpyFormatError(f"{path}: bad header: {e}") from None
        names = dtype.names or ()
        if not names or names[0] != TIME_FIELD or meta.get("fortran_order"):
            raise NpyFormatError(f"{path}: not a recording (first field must be {TIME_FIELD!r})")
        whole = (os.fstat(f.fileno()).st_size - (8 + width + size)) // dtype.itemsize
        return np.fromfile(f, dtype=dtype, count=whole)


def read_npy(path: str | Path) -> Recording:
    """A recording from a .npy results file (the same Recording its CSV would give)."""
    table = read_npy_table(path)
    names = (table.dtype.names or ())[1:]
    signals = {name: table[name].astype(np.float64) for name in names}
    return Recording(table[TIME_FIELD] / 1e9, signals)


def read_recording(path: str | Path) -> Recording:
    """A recorded time series in either format, by its suffix (.npy, else CSV)."""
    return read_npy(path) if Path(path).suffix == ".npy" else read_csv(path)
