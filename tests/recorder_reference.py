"""The recorder's CSV text as it was written row by row before the block recorder: the
reference the block recorder's output is compared with, byte for byte."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim.portnames import element_names
from cosim.time import NS_PER_S


def format_time(t_ns: int) -> str:
    sign = "-" if t_ns < 0 else ""
    whole, frac = divmod(abs(t_ns), NS_PER_S)
    return sign + f"{whole}.{frac:09d}".rstrip("0").rstrip(".")


class RowByRowCsv:
    """Observer: header, then per recorded instant `format_time(t),repr(v1),...` (floats)."""

    name = "reference"

    def __init__(self, path: Path, signals, period_ns: int):
        self.path, self.signals, self.period_ns = Path(path), list(signals), period_ns
        self.lines: list[str] = []
        self._next_ns = 0

    def start(self, execution) -> None:
        cols = ["time"]
        for unit, port in self.signals:
            size = execution.system.units[unit].description.output(port).size
            cols += element_names(f"{unit}.{port}", size)
        self.lines = [",".join(cols)]
        self._next_ns = execution.start_ns

    def observe(self, t_ns: int, execution) -> None:
        if t_ns < self._next_ns and t_ns != execution.stop_ns:
            return
        while self._next_ns <= t_ns:
            self._next_ns += self.period_ns
        parts = [execution.value(u, p) for u, p in self.signals]
        row = np.concatenate(parts).tolist() if parts else []
        self.lines.append(",".join([format_time(t_ns), *map(repr, row)]))

    def finish(self, execution, error) -> None:
        self.path.write_text("\n".join(self.lines) + "\n", encoding="ascii")
