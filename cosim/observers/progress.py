"""Progress of long runs on stderr: simulated time, real-time factor, estimated time left."""

from __future__ import annotations

import sys
import time
from typing import TextIO

from cosim.execution import Execution
from cosim.time import to_s


class Progress:
    """Prints a line at most every `interval` wall seconds, overwritten in place on a TTY
    unless `inline` is False (runs in parallel share the terminal: one line each)."""

    def __init__(
        self,
        stream: TextIO | None = None,
        interval: float = 1.0,
        label: str = "",
        inline: bool = True,
    ):
        self.stream = stream or sys.stderr
        self.interval = interval
        self.label = label
        self._t0 = 0.0
        self._last = 0.0
        self._tty = inline and bool(getattr(self.stream, "isatty", lambda: False)())

    def start(self, execution: Execution) -> None:
        self._t0 = self._last = time.monotonic()

    def observe(self, t_ns: int, execution: Execution) -> None:
        now = time.monotonic()
        if now - self._last < self.interval:
            return
        self._last = now
        self._print(execution, t_ns, now, final=False)

    def _print(self, execution: Execution, t_ns: int, now: float, final: bool) -> None:
        total = to_s(execution.stop_ns - execution.start_ns)
        done = to_s(t_ns - execution.start_ns)
        wall = max(now - self._t0, 1e-9)
        rtf = done / wall
        left = (total - done) / rtf if rtf > 0 else float("inf")
        pct = 100.0 * done / total if total else 100.0
        line = (
            f"{self.label}t = {to_s(t_ns):8.3f} s / {to_s(execution.stop_ns):.3f} s "
            f"({pct:5.1f} %)  {rtf:6.1f}x real time  "
            + ("done" if final else f"~{left:5.1f} s left")
        )
        end = "\n" if final or not self._tty else ""
        self.stream.write(("\r" if self._tty else "") + line + end)
        self.stream.flush()

    def finish(self, execution: Execution, error: BaseException | None) -> None:
        if error is None:
            self._print(execution, execution.stop_ns, time.monotonic(), final=True)
        elif self._tty:
            self.stream.write("\n")
