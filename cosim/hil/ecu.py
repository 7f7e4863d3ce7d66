"""A simulated drive ECU: speaks only CAN, runs the drive's dynamics and PID at 1 kHz.

The stand-in for real hardware on the far side of the bridge: it reads COMMAND frames, steps
`cosim.hil.drive.Drive`, answers with FEEDBACK (measured position) and sends HEARTBEAT frames.

- `mode: realtime`: a step every `period` of wall-clock time (1 ms), feedback every step; late
  steps are counted as overruns. Commands are applied when they arrive.
- `mode: lockstep`: one step per position or torque command received, its feedback carries the
  command's counter, so a simulation that waits for the answer gets a result independent of the
  wall clock. A hold (the bridge's safe value) changes the mode but is not a time step.

Its own watchdog: no valid command for `watchdog` (realtime mode) makes it hold position, as a
drive does when its master goes quiet. Lifecycle: `Ecu(cfg)` -> `run(stop_event)` (blocks,
owns the bus it opened) -> returns its statistics.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from cosim.hil import codecs as c
from cosim.hil.config import _check_can, _check_id, read_config
from cosim.hil.drive import Drive, DriveParams
from cosim.hil.errors import BridgeFileError, FrameError
from cosim.hil.health import RollingCounter
from cosim.scenario.schema import Duration
from cosim.scenario.strict import Problems

log = logging.getLogger("cosim.hil.ecu")


@dataclass
class EcuIds:
    """The CAN ids the ECU listens and answers on (11-bit)."""

    command: int = 0x201
    feedback: int = 0x181
    heartbeat: int = 0x701  # the ECU's own
    bridge_heartbeat: int = 0x700


@dataclass
class EcuConfig:
    """An ECU file. `can` goes to `can.Bus(**can)` as in a bridge file."""

    name: str = "ecu"
    can: dict[str, Any] = field(default_factory=dict)
    node: int = 2
    ids: EcuIds = field(default_factory=EcuIds)
    mode: Literal["realtime", "lockstep"] = "realtime"
    period: Duration = Duration(1_000_000)  # control and dynamics step
    heartbeat_period: Duration = Duration(10_000_000)
    watchdog: Duration = Duration(50_000_000)  # realtime: no command for this long -> hold
    drive: DriveParams = field(default_factory=DriveParams)


def load_ecu(path: str | Path) -> EcuConfig:
    path = Path(path)
    problems = Problems(str(path))
    cfg = read_config(path, EcuConfig, problems)
    if cfg is not None:
        _check_can(cfg.can, problems)
        for name in ("command", "feedback", "heartbeat", "bridge_heartbeat"):
            _check_id(f"ids.{name}", getattr(cfg.ids, name), False, problems)
        for name in ("period", "heartbeat_period", "watchdog"):
            if getattr(cfg, name) is not None and getattr(cfg, name) <= 0:
                problems.add(name, "must be > 0")
    if problems or cfg is None:
        raise BridgeFileError(problems)
    return cfg


class Ecu:
    """One simulated drive on a CAN bus (see the module docstring)."""

    def __init__(self, cfg: EcuConfig, bus: Any = None):
        self.cfg = cfg
        self._bus, self._own_bus = bus, bus is None
        self.drive = Drive(cfg.drive)
        self.mode, self.value = c.MODE_HOLD, 0.0
        self.counters: Counter[str] = Counter()
        self.rejected: Counter[str] = Counter()
        self._cmd_counter = RollingCounter(8)
        self._fb_counter = 0
        self._hb_counter = 0
        self._last_cmd_ns: int | None = None
        self.worst_late_ms = 0.0

    def run(self, stop: threading.Event) -> dict[str, Any]:
        import can

        if self._bus is None:
            self._bus = can.Bus(**self.cfg.can)
        try:
            if self.cfg.mode == "lockstep":
                self._run_lockstep(stop)
            else:
                self._run_realtime(stop)
        finally:
            if self._own_bus:
                try:
                    self._bus.shutdown()
                except Exception as e:  # the far end may be gone already
                    log.warning("ecu %s: closing the CAN bus: %r", self.cfg.name, e)
        return self.stats()

    def stats(self) -> dict[str, Any]:
        return {
            "ecu": self.cfg.name,
            "mode": self.cfg.mode,
            **self.counters,
            "rejected": dict(self.rejected),
            "worst_late_ms": round(self.worst_late_ms, 3),
            "q": self.drive.q,
        }

    # -- loops ----------------------------------------------------------------------------------

    def _run_realtime(self, stop: threading.Event) -> None:
        period, dt = int(self.cfg.period), int(self.cfg.period) / 1e9
        next_step = next_hb = time.monotonic_ns()
        while not stop.is_set():
            now = time.monotonic_ns()
            if now < next_step:
                self._receive(min(next_step - now, 5_000_000) / 1e9, now)
                continue
            late = now - next_step
            if late > period:
                self.counters["overruns"] += 1
                self.worst_late_ms = max(self.worst_late_ms, late / 1e6)
                next_step = now  # do not try to catch up a backlog of steps
            next_step += period
            if self._watchdog_expired(now):
                self.mode = c.MODE_HOLD
            self.drive.step(dt, self.mode, self.value)
            self.counters["steps"] += 1
            self._feedback()
            if now >= next_hb:
                self._heartbeat()
                next_hb += int(self.cfg.heartbeat_period)

    def _run_lockstep(self, stop: threading.Event) -> None:
        next_hb = time.monotonic_ns()
        dt = int(self.cfg.period) / 1e9
        while not stop.is_set():
            now = time.monotonic_ns()
            if now >= next_hb:
                self._heartbeat()
                next_hb = now + int(self.cfg.heartbeat_period)
            cmd = self._receive(min(next_hb - now, 5_000_000) / 1e9, now)
            if cmd is not None and cmd.mode != c.MODE_HOLD:  # a safe hold is no time step
                self.drive.step(dt, cmd.mode, cmd.value)
                self.counters["steps"] += 1
                self._fb_counter = cmd.counter - 1  # the answer carries the command's counter
                self._feedback()

    def _watchdog_expired(self, now: int) -> bool:
        last = self._last_cmd_ns
        return last is not None and now - last > int(self.cfg.watchdog)

    # -- frames ---------------------------------------------------------------------------------

    def _receive(self, timeout: float, now: int) -> c.Command | None:
        """Read one frame (waiting up to timeout); the command it carried, if any."""
        try:
            msg = self._bus.recv(timeout=max(timeout, 0.0))
        except Exception as e:  # counted; a drive keeps its last command
            self.counters["bus_errors"] += 1
            log.warning("ecu %s: CAN receive failed: %r", self.cfg.name, e)
            time.sleep(0.001)
            return None
        if msg is None or msg.is_error_frame:
            return None
        ids = self.cfg.ids
        if msg.arbitration_id == ids.bridge_heartbeat:
            self.counters["bridge_heartbeats"] += 1
            return None
        if msg.arbitration_id != ids.command:
            return None  # other nodes' traffic
        try:
            cmd = c.unpack_command(bytes(msg.data))
            self._cmd_counter.accept(cmd.counter)
        except FrameError as e:
            self.rejected[e.reason] += 1
            return None
        self.counters["commands"] += 1
        self.mode, self.value, self._last_cmd_ns = cmd.mode, cmd.value, time.monotonic_ns()
        return cmd

    def _send(self, can_id: int, data: bytes) -> None:
        import can

        try:
            self._bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))
        except Exception as e:
            self.counters["bus_errors"] += 1
            log.warning("ecu %s: CAN send failed: %r", self.cfg.name, e)

    def _feedback(self) -> None:
        self._fb_counter = (self._fb_counter + 1) & 0xFF
        status = c.STATUS_HOLDING if self.mode == c.MODE_HOLD else c.STATUS_TRACKING
        try:
            frame = c.pack_feedback(self._fb_counter, status, self.drive.q)
        except FrameError:  # beyond the int32 range of the frame: report a fault, not a value
            self.counters["feedback_range"] += 1
            frame = c.pack_feedback(self._fb_counter, c.STATUS_FAULT, 0.0)
        self._send(self.cfg.ids.feedback, frame)
        self.counters["feedback"] += 1

    def _heartbeat(self) -> None:
        state = c.STATE_SAFE if self.mode == c.MODE_HOLD else c.STATE_OPERATIONAL
        self._send(self.cfg.ids.heartbeat, c.pack_heartbeat(self.cfg.node, state, self._hb_counter))
        self._hb_counter = (self._hb_counter + 1) & 0xFFFF
        self.counters["heartbeats"] += 1
