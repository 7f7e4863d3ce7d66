"""The simulation's end of a bridged drive: publish commands, read feedback and bridge status.

`DriveClient` is what a simulation process (or a benchmark) uses to talk to a drive behind a
bridge: commands go out in the link wire format on the command key, measured positions come
back on the feedback key, and the bridge's JSON status is watched so that a lost heartbeat or a
stale stream stops the caller with the bridge's cause (`check()` raises HilError).

Lifecycle: `DriveClient(session, ...)` declares a publisher and two subscribers on a session
the caller owns; `close()` undeclares them (before the caller closes the session).
"""

from __future__ import annotations

import json
import threading
import time
from typing import Any

from cosim.hil.codecs import Sample
from cosim.hil.errors import HilError
from cosim.hil.zenoh_io import from_wire, stream_publisher, to_wire
from cosim.links import wire


class DriveClient:
    """Commands out, feedback and status in (see the module docstring)."""

    def __init__(self, session: Any, command_key: str, feedback_key: str, status_key: str):
        self._pub = stream_publisher(session, command_key)
        self._cond = threading.Condition()
        self._decoder = wire.Decoder("drive-client")
        self._feedback_key = feedback_key
        self.feedback: list[tuple[int, Sample]] = []  # (receive time ns, sample)
        self.statuses: list[dict[str, Any]] = []
        self._seq = 0
        self._subs = [
            session.declare_subscriber(feedback_key, self._on_feedback),
            session.declare_subscriber(status_key, self._on_status),
        ]

    def send(self, value: float, t_ns: int = 0) -> int:
        """Publish one command; returns its sequence number."""
        self._seq += 1
        self._pub.put(to_wire(Sample(self._seq, t_ns, (float(value),))))
        return self._seq

    def wait_feedback(self, count: int, timeout: float) -> Sample:
        """Block until at least `count` feedback samples arrived; the latest. HilError on
        timeout (naming the last bridge status) or when the bridge reports a safe state."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while len(self.feedback) < count:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise HilError(
                        f"no feedback on {self._feedback_key} within {timeout:g} s "
                        f"(bridge status: {self.last_status()})"
                    )
                self._cond.wait(left)
            return self.feedback[-1][1]

    def wait_status(self, state: str, timeout: float, cause: str = "") -> dict[str, Any]:
        """Block until the bridge reports `state` ('ok', 'safe', ...) with `cause` in its
        cause text; HilError on timeout. Statuses received before the call count too."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                for s in reversed(self.statuses):
                    if s.get("state") == state and cause in str(s.get("cause")):
                        return s
                left = deadline - time.monotonic()
                if left <= 0:
                    raise HilError(
                        f"bridge did not report {state!r} within {timeout:g} s "
                        f"(last: {self.last_status()})"
                    )
                self._cond.wait(left)

    def wait_ready(self, timeout: float) -> dict[str, Any]:
        """Block until the bridge can take commands: 'ok', or 'safe' only because command
        streams are stale (they wait for this simulation's first command). HilError at once
        when the far node's heartbeat is lost (with the bridge's cause), or on timeout."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                s = self.last_status()
                if s is not None and s.get("state") == "ok":
                    return s
                if s is not None and s.get("state") == "safe":
                    if "heartbeat" in s.get("causes", ["heartbeat"]):
                        raise HilError(f"bridge {s.get('bridge')}: {s.get('cause')}")
                    return s
                left = deadline - time.monotonic()
                if left <= 0:
                    raise HilError(f"bridge not ready within {timeout:g} s (last: {s})")
                self._cond.wait(left)

    def fresh_stats(self, timeout: float) -> dict[str, Any] | None:
        """The bridge's statistics from a status that arrives after this call (the bridge
        publishes one at least every stats period); the last known ones after `timeout`
        (None if none came at all). Never raises: the end of a run calls it."""
        deadline = time.monotonic() + timeout
        with self._cond:
            n = len(self.statuses)
            while len(self.statuses) == n and time.monotonic() < deadline:
                self._cond.wait(max(0.0, deadline - time.monotonic()))
            for s in reversed(self.statuses):
                if "stats" in s:
                    return s["stats"]
        return None

    def last_status(self) -> dict[str, Any] | None:
        return self.statuses[-1] if self.statuses else None

    def check(self) -> None:
        """Raise HilError with the bridge's cause if its last status is not 'ok'."""
        s = self.last_status()
        if s is not None and s.get("state") == "safe":
            raise HilError(f"bridge {s.get('bridge')}: {s.get('cause')}")

    def close(self) -> None:
        for s in self._subs:
            s.undeclare()
        self._subs.clear()
        self._pub.undeclare()

    def _on_feedback(self, zsample: Any) -> None:
        sample = from_wire(self._decoder, zsample.payload.to_bytes(), self._feedback_key, 2)
        if sample is not None:
            with self._cond:
                self.feedback.append((time.monotonic_ns(), sample))
                self._cond.notify_all()

    def _on_status(self, zsample: Any) -> None:
        try:
            status = json.loads(zsample.payload.to_bytes())
        except ValueError:
            return
        with self._cond:
            self.statuses.append(status)
            self._cond.notify_all()
