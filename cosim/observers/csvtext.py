"""The text of CSV rows from typed column blocks, byte for byte what Python's repr() writes.

A recorded row is `time,<values>`: time as exact decimal seconds of integer nanoseconds, a
float as its shortest round-trip repr, an integer as its decimal digits, a bool as 0 or 1, a
text (FMI String) in double quotes with `"` doubled (RFC 4180) and backslash, CR and LF
escaped as `\\`, `\r`, `\n` (so a row stays one line: a cut file still ends between rows),
bytes (FMI Binary) as `0x` and their hexadecimal digits. Rows are UTF-8.
Python's float repr costs about a microsecond a value, the largest part of a 1 kHz run with
forty recorded columns, so a block of rows is formatted by a small C kernel (csvfmt.c, built
with the system C compiler on first use and kept in a cache folder). The kernel proves every
float it writes and hands the rare value it cannot decide alone back to repr() (see the C
file): the output is the same bytes with or without it. Without a C compiler the pure
Python path below writes the same bytes, slower.
"""

from __future__ import annotations

import ctypes
import subprocess
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from cosim import native
from cosim.recording import quote_text
from cosim.time import NS_PER_S

SLOT = 32  # bytes per formatted value (the longest repr of a float64 is 24)
KINDS = {"float": 0, "int": 1, "uint": 2, "bool": 3, "time": 4}
SOURCE = Path(__file__).with_name("csvfmt.c")


def kind_of(dtype: str) -> str:
    """The column kind of a port dtype ('float64' -> 'float'); ValueError for other types."""
    if dtype in ("str", "bytes"):
        return "text" if dtype == "str" else "bytes"
    d = np.dtype(dtype)
    if d.kind == "b":
        return "bool"
    if d.kind == "f":
        return "float"
    if d.kind == "i":
        return "int"
    if d.kind == "u":
        return "uint"
    raise ValueError(f"dtype {dtype!r} cannot be recorded (numbers, bools, text, bytes only)")


# the element type each kind is buffered in (exact for every port dtype of that kind)
STORAGE = {
    "float": np.float64,
    "int": np.int64,
    "uint": np.uint64,
    "bool": np.bool_,
    "time": np.int64,
    "text": np.object_,
    "bytes": np.object_,
}
TEXT_KINDS = ("text", "bytes")  # formatted by Python alone


def format_time(t_ns: int) -> str:
    """Exact decimal seconds from integer nanoseconds ('0.034483', '2')."""
    sign = "-" if t_ns < 0 else ""
    whole, frac = divmod(abs(t_ns), NS_PER_S)
    text = f"{whole}.{frac:09d}".rstrip("0").rstrip(".")
    return sign + text


def _python_texts(kind: str, column: np.ndarray) -> list[str]:
    values = column.tolist()
    if kind == "float":
        return list(map(float.__repr__, values))
    if kind == "bool":
        return ["1" if v else "0" for v in values]
    if kind == "time":
        return list(map(format_time, values))
    if kind == "text":
        return [quote_text(str(v)) for v in values]
    if kind == "bytes":
        return ["0x" + bytes(v).hex() for v in values]
    return list(map(int.__repr__, values))


Column = tuple[str, np.ndarray]  # (kind, (rows, width) block of STORAGE[kind])


def format_rows_python(columns: Sequence[Column]) -> bytes:
    """The reference: CSV lines of the blocks side by side, formatted by Python alone."""
    texts: list[list[str]] = []
    for kind, block in columns:
        for k in range(block.shape[1]):
            texts.append(_python_texts(kind, block[:, k]))
    if not texts or not texts[0]:
        return b""
    return ("\n".join(map(",".join, zip(*texts, strict=True))) + "\n").encode("utf-8")


class RowFormatter:
    """Formats up to `rows` rows of `columns` layout at a time; native kernel if available."""

    def __init__(self, rows: int, ncols: int, native: bool | None = None):
        self.ncols = ncols
        self.lib = load_kernel() if native is not False else None
        if native and self.lib is None:
            raise RuntimeError("the C row formatter could not be built (no C compiler?)")
        self._slots = np.empty((rows, max(ncols, 1), SLOT), dtype=np.uint8)
        self._lens = np.empty((rows, max(ncols, 1)), dtype=np.uint8)
        self._out = np.empty(rows * (ncols * (SLOT + 1) + 1) + SLOT, dtype=np.uint8)

    def format(self, columns: Sequence[Column], n: int) -> bytes:
        """The lines of the first n rows of the blocks."""
        if self.lib is None or n == 0 or any(k in TEXT_KINDS for k, _ in columns):
            return format_rows_python([(k, b[:n]) for k, b in columns])
        lib, slots, lens = self.lib, self._slots, self._lens
        col = 0
        for kind, block in columns:
            width = block.shape[1]
            if width:
                lib.format_block(
                    KINDS[kind], block.ctypes.data, block.strides[0], n, width,
                    slots.ctypes.data, lens.ctypes.data, self.ncols, col,
                )  # fmt: skip
            if kind == "float":
                self._fill_undecided(block, n, col, width)
            col += width
        out = self._out
        size = lib.join_rows(n, self.ncols, slots.ctypes.data, lens.ctypes.data, out.ctypes.data)
        return out[:size].tobytes()

    def _fill_undecided(self, block: np.ndarray, n: int, col: int, width: int) -> None:
        """repr() for the floats the kernel left to Python (length 0)."""
        for i, k in zip(*np.nonzero(self._lens[:n, col : col + width] == 0), strict=True):
            text = repr(float(block[i, k])).encode("ascii")
            self._slots[i, col + k, : len(text)] = np.frombuffer(text, dtype=np.uint8)
            self._lens[i, col + k] = len(text)


_KERNEL: list = []  # [ctypes.CDLL | None] once tried


def load_kernel() -> ctypes.CDLL | None:
    """The compiled csvfmt.c (built once per source version into the cache), or None."""
    if _KERNEL:
        return _KERNEL[0]
    lib = None
    try:
        lib = _load(native.build(SOURCE))
    except (OSError, subprocess.SubprocessError):
        lib = None
    _KERNEL.append(lib)
    return lib


def _load(path: Path) -> ctypes.CDLL:
    lib = ctypes.CDLL(str(path))
    c_long, ptr = ctypes.c_long, ctypes.c_void_p
    # kind, base, row stride, rows, width, slots, lens, ncols, col
    lib.format_block.argtypes = [ctypes.c_int, ptr, *[c_long] * 3, ptr, ptr, c_long, c_long]
    lib.format_block.restype = None
    lib.join_rows.argtypes = [c_long, c_long, ptr, ptr, ptr]
    lib.join_rows.restype = c_long
    return lib
