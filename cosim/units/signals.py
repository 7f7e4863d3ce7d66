"""Reference signal sources: sinusoid, finite Fourier series (eq. 5.47), CSV table, constant.

Each outputs the value `y` and, where defined, its first and second time derivatives `y_dot`,
`y_ddot` (analytic), because the controllers need q_d, q_d_dot, q_d_ddot. Outputs at t depend
only on t: feedthrough units without inputs (they step first at every instant).
"""

from __future__ import annotations

import csv
import io
import re
from pathlib import Path

import numpy as np

from cosim.unit import Port, UnitDescription
from cosim.units.builtin import BuiltinUnit
from cosim.units.reading import MAX_TABLE_BYTES, InputFileError, read_text


def _signal_ports(size: int, unit: str) -> tuple[Port, ...]:
    rate = f"{unit}/s" if unit else "1/s"
    acc = f"{unit}/s2" if unit else "1/s2"
    return (
        Port("y", size, unit, "value"),
        Port("y_dot", size, rate, "first time derivative"),
        Port("y_ddot", size, acc, "second time derivative"),
    )


class Sinusoid(BuiltinUnit):
    """y = offset + amplitude * sin(omega * t + phase), per component."""

    def __init__(self, name: str, size: int = 1, unit: str = ""):
        super().__init__(name)
        self.size, self.unit = int(size), unit

    def describe(self) -> UnitDescription:
        n = self.size
        return UnitDescription(
            outputs=_signal_ports(n, self.unit),
            parameters=(
                Port("amplitude", n, self.unit, "amplitude", (1.0,)),
                Port("omega", n, "rad/s", "angular frequency", (1.0,)),
                Port("phase", n, "rad", "phase at t = 0", (0.0,)),
                Port("offset", n, self.unit, "constant offset", (0.0,)),
            ),
            feedthrough=True,
            kind="sinusoid",
        )

    def configure(self) -> None:
        a, w = self.params["amplitude"], self.params["omega"]
        self._aw, self._aw2 = a * w, -a * w * w

    def compute(self, t: float) -> dict[str, np.ndarray]:
        arg = self.params["omega"] * t + self.params["phase"]
        s = np.sin(arg)
        return {
            "y": self.params["offset"] + self.params["amplitude"] * s,
            "y_dot": self._aw * np.cos(arg),
            "y_ddot": self._aw2 * s,
        }


class FourierSeries(BuiltinUnit):
    """Finite Fourier series of eq. 5.47, per component i:

    X_i(t) = sum_{j=1..n} ( sin(w0 j t) / (w0 j) * s_i^j - cos(w0 j t) / (w0 j) * c_i^j ) + X0_i

    `s` and `c` are (size x n) matrices given row by row (component-major) as flat vectors.
    """

    def __init__(self, name: str, size: int = 6, harmonics: int = 5, unit: str = ""):
        super().__init__(name)
        self.size, self.n, self.unit = int(size), int(harmonics), unit

    def describe(self) -> UnitDescription:
        m = self.size * self.n
        return UnitDescription(
            outputs=_signal_ports(self.size, self.unit),
            parameters=(
                Port("omega0", 1, "rad/s", "fundamental frequency", (0.1,)),
                Port("s", m, "", "sine coefficients s_i^j, component-major", (0.0,)),
                Port("c", m, "", "cosine coefficients c_i^j, component-major", (0.0,)),
                Port("x0", self.size, self.unit, "offset X0_i", (0.0,)),
            ),
            feedthrough=True,
            kind="fourier",
        )

    def parameter_problems(self, given: dict[str, np.ndarray]) -> dict[str, str]:
        """Checked while planning: eq. 5.47 divides by omega0 j."""
        omega0 = given.get("omega0")
        if omega0 is not None and not float(omega0[0]) > 0:
            return {"omega0": f"must be > 0 (eq. 5.47 divides by omega0), got {float(omega0[0])}"}
        return {}

    def configure(self) -> None:
        self._s = self.params["s"].reshape(self.size, self.n)
        self._c = self.params["c"].reshape(self.size, self.n)
        self._wj = self.params["omega0"][0] * np.arange(1, self.n + 1)

    def compute(self, t: float) -> dict[str, np.ndarray]:
        wj = self._wj
        sn, cs = np.sin(wj * t), np.cos(wj * t)
        y = (self._s @ (sn / wj)) - (self._c @ (cs / wj)) + self.params["x0"]
        yd = self._s @ cs + self._c @ sn
        ydd = self._s @ (-wj * sn) + self._c @ (wj * cs)
        return {"y": y, "y_dot": yd, "y_ddot": ydd}


class Table(BuiltinUnit):
    """Piecewise-linear interpolation of a CSV table (first column time in s; held at ends).

    Derivatives are those of the interpolant (y_dot piecewise constant, y_ddot zero). With
    `start_input`, the table holds its first row until its `start` input is raised (an event,
    cosim.scenario.events), and its time counts from that instant."""

    def __init__(
        self,
        name: str,
        file: str | Path,
        columns: list[str] | None = None,
        start_input: bool = False,
    ):
        super().__init__(name)
        self.file = Path(file)
        self.t, self.data, self.columns = read_table(self.file, columns)
        self.start_input = bool(start_input)
        self.started_ns: int | None = None

    def describe(self) -> UnitDescription:
        n = self.data.shape[1]
        inputs: tuple[Port, ...] = ()
        if self.start_input:  # an event's `raised` output: the table's time 0 is that instant
            inputs = (Port("start", 1, "", "table time starts when this becomes > 0.5"),)
        return UnitDescription(
            inputs=inputs, outputs=_signal_ports(n, ""), feedthrough=True, kind="table"
        )

    def configure(self) -> None:
        self.started_ns = None

    def do_step(self, t_ns: int, dt_ns: int) -> None:
        if self.start_input:
            if self.started_ns is None and self.inputs["start"][0] > 0.5:
                self.started_ns = t_ns
            if self.started_ns is None:
                self._outputs = self.compute(self.t[0])
                return
            t_ns -= self.started_ns  # integer: the same instant in every process
        self._outputs = self.compute(t_ns / 1e9)

    def compute(self, t: float) -> dict[str, np.ndarray]:
        if self.start_input and self.started_ns is None:
            t = self.t[0]  # waiting for its start: the first row
        k = int(np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 2))
        t0, t1 = self.t[k], self.t[k + 1]
        slope = (self.data[k + 1] - self.data[k]) / (t1 - t0)
        if t <= self.t[0] or t >= self.t[-1]:
            y = self.data[0] if t <= self.t[0] else self.data[-1]
            return {"y": y.copy(), "y_dot": np.zeros_like(y), "y_ddot": np.zeros_like(y)}
        y = self.data[k].copy() if t == t0 else self.data[k] + slope * (t - t0)  # exact at nodes
        return {"y": y, "y_dot": slope, "y_ddot": np.zeros_like(y)}


_NUMBER = re.compile(r"[ \t]*[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]{1,3})?[ \t]*")


def read_table(path: Path, columns: list[str] | None) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Read a CSV table with a header; ValueError names the file, line and column at fault.

    Bounded (a regular UTF-8 file of at most MAX_TABLE_BYTES); every row as wide as the
    header; every cell an ASCII decimal number, finite. Messages never quote the file's
    content (a path may point at a file the user did not mean to show)."""
    try:
        text = read_text(Path(path), MAX_TABLE_BYTES)
    except InputFileError as e:
        raise ValueError(f"{path}: {e}") from None
    try:
        rows = [r for r in csv.reader(io.StringIO(text, newline="")) if r]
    except csv.Error as e:
        raise ValueError(f"{path}: not a readable CSV table ({e})") from None
    if len(rows) < 3:
        raise ValueError(f"{path}: a table needs a header and at least two rows")
    header = [h.strip() for h in rows[0]]
    if len(header) < 2:
        raise ValueError(f"{path}: the header needs a time column and at least one more")
    chosen = list(columns) if columns is not None else header[1:]
    if not chosen or not all(isinstance(c, str) for c in chosen):
        raise ValueError(f"{path}: columns must be a non-empty list of column names")
    missing = [c for c in chosen if c not in header[1:]]
    if missing:
        raise ValueError(f"{path}: no column(s) {missing} in its header")
    values = np.empty((len(rows) - 1, len(header)))
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise ValueError(f"{path}: row {i} has {len(row)} fields, the header {len(header)}")
        for j, cell in enumerate(row):
            if not _NUMBER.fullmatch(cell):
                raise ValueError(f"{path}: row {i}, column {j + 1}: not a decimal number")
            values[i - 2, j] = float(cell)
    if not np.all(np.isfinite(values)):
        i, j = np.argwhere(~np.isfinite(values))[0]
        raise ValueError(f"{path}: row {i + 2}, column {j + 1}: not a finite number")
    t = values[:, 0]
    if np.any(np.diff(t) <= 0):
        raise ValueError(f"{path}: the time column must increase strictly")
    idx = [header.index(c) for c in chosen]
    return t, values[:, idx], chosen


class Constant(BuiltinUnit):
    """y = value (a held vector), e.g. a set-point or a zero disturbance."""

    def __init__(self, name: str, size: int = 1, unit: str = ""):
        super().__init__(name)
        self.size, self.unit = int(size), unit

    def describe(self) -> UnitDescription:
        return UnitDescription(
            outputs=(Port("y", self.size, self.unit, "value"),),
            parameters=(Port("value", self.size, self.unit, "the constant", (0.0,)),),
            feedthrough=True,
            kind="constant",
        )

    def compute(self, t: float) -> dict[str, np.ndarray]:
        return {"y": self.params["value"].copy()}
