"""Link health: rolling counters, freshness and the counts a bridge reports.

Everything here is plain state updated by the bridge's threads under its lock; no I/O. Times
are `time.monotonic_ns()` of the bridge's own clock (wall time, not simulation time): a
heartbeat or a stream is stale when the bridge has not heard it for its timeout.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Any

from cosim.hil.errors import FrameError


class RollingCounter:
    """Checks a rolling counter of `bits` bits: +1 is in order, a jump forward of less than half
    the range is a gap (delivered, counted), a repeat or a step back is rejected ('counter')."""

    def __init__(self, bits: int):
        self.modulo = 1 << bits
        self.last: int | None = None

    def accept(self, value: int) -> int:
        """The number of values skipped (0 in order); FrameError for a repeated or old one."""
        if self.last is None:
            self.last = value
            return 0
        step = (value - self.last) % self.modulo
        if step == 0 or step >= self.modulo // 2:
            raise FrameError("counter", f"counter {value} after {self.last}")
        self.last = value
        return step - 1

    def reset(self) -> None:
        """Forget the last value (a restarted sender starts its counter anew)."""
        self.last = None


@dataclass
class RouteStats:
    """Counts of one route, both directions; `last_ns` is when fresh data last arrived."""

    forwarded: int = 0  # samples delivered to the other side
    frames: int = 0  # CAN frames sent (to_can) or received (from_can) on the route's ids
    rejected: Counter[str] = field(default_factory=Counter)  # CAN frames by FrameError reason
    wire_rejected: int = 0  # Zenoh messages dropped (malformed, wrong size, old seq)
    gaps: int = 0  # samples missing by sequence number
    stale_events: int = 0  # times the stream went quiet for longer than its timeout
    safe_sent: int = 0  # safe-value frames sent in place of commands
    last_ns: int | None = None
    stale: bool = False

    def as_dict(self) -> dict[str, Any]:
        return {
            "forwarded": self.forwarded,
            "frames": self.frames,
            "rejected": dict(self.rejected),
            "wire_rejected": self.wire_rejected,
            "gaps": self.gaps,
            "stale_events": self.stale_events,
            "safe_sent": self.safe_sent,
            "stale": self.stale,
        }


@dataclass
class HeartbeatStats:
    """The far node's heartbeat as the bridge sees it, and the bridge's own."""

    sent: int = 0
    received: int = 0
    gaps: int = 0
    lost_events: int = 0  # times the far heartbeat stayed away longer than its timeout
    recovered_events: int = 0  # times it came back after a loss
    last_ns: int | None = None
    lost: bool = True  # until the first heartbeat arrives
    far_state: int | None = None
    detect_ms: list[float] = field(default_factory=list)  # loss detected this long after the
    # last heartbeat (bounded by timeout + the supervisor's tick)

    def as_dict(self) -> dict[str, Any]:
        return {
            "sent": self.sent,
            "received": self.received,
            "gaps": self.gaps,
            "lost_events": self.lost_events,
            "recovered_events": self.recovered_events,
            "lost": self.lost,
            "far_state": self.far_state,
            "detect_ms": [round(x, 3) for x in self.detect_ms],
        }


@dataclass
class BusStats:
    """The CAN bus as a whole: frames seen, frames on no route, bus and error frames."""

    rx: int = 0  # frames received
    tx: int = 0  # frames sent
    rx_bytes: int = 0  # data bytes of the frames received
    tx_bytes: int = 0  # data bytes of the frames sent
    unknown_id: int = 0
    error_frames: int = 0
    bus_errors: int = 0  # exceptions from the python-can bus (send or receive)

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)
