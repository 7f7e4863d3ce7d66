"""The bridge: a gateway process between Zenoh key expressions and a CAN bus.

Lifecycle: `Bridge(cfg)` -> `start()` (opens the CAN bus as `can.Bus(**cfg.can)` and a Zenoh
peer session, declares one subscriber per to_can route and one publisher per from_can route,
starts two threads) -> runs until `stop()` (idempotent: undeclares, joins the threads, closes
the session and the bus). A caller may hand in an open bus (the in-process `virtual` variant);
the bridge then closes only what it opened.

Threads: the receive thread reads the bus (python-can's `recv` with a short timeout, every
exception counted, so it cannot die silently as a Notifier listener would); Zenoh's own thread
delivers commands, forwarded at once; the supervisor ticks at <= 1/10 heartbeat period: own
heartbeat, the far heartbeat's age, stale streams, safe values, status and statistics.

Safety: a to_can route sends its safe value (hold / zero torque / a number) at its period while
its stream is stale or after the far heartbeat was lost; commands arriving then are withheld
until the heartbeat is back (a restarted ECU is picked up again). Routes without a safe value
(pose streams) keep forwarding. Every change of state is
published as JSON on `status_key`, with the cause, for the simulation to stop on.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cosim.hil import codecs as c
from cosim.hil.codecs import Sample
from cosim.hil.config import BridgeConfig, RouteConfig, heartbeat_timeout_ns, route_timeout_ns
from cosim.hil.errors import FrameError
from cosim.hil.health import BusStats, HeartbeatStats, RollingCounter, RouteStats
from cosim.hil.routes import CODECS, Feed, RouteCodec
from cosim.hil.zenoh_io import from_wire, open_session, stream_publisher, to_wire
from cosim.links import wire

log = logging.getLogger("cosim.hil.bridge")
DEFAULT_SAFE = {"position_command": "hold", "torque_command": "zero"}


@dataclass
class _Route:
    name: str
    cfg: RouteConfig
    codec: RouteCodec
    timeout_ns: int
    safe: float | str
    safe_period_ns: int
    feed: Feed
    counter: RollingCounter
    stats: RouteStats = field(default_factory=RouteStats)
    wire_decoder: wire.Decoder = field(default_factory=wire.Decoder)
    last: Sample | None = None  # last sample from Zenoh (to_can)
    tx_counter: int = 0  # counter of the frames the bridge sends on this route
    pub_seq: int = 0  # seq of the samples the bridge publishes (from_can)
    next_safe_ns: int = 0
    publisher: Any = None


class Bridge:
    """A Zenoh <-> CAN gateway for one bridge file (see the module docstring)."""

    def __init__(self, cfg: BridgeConfig, bus: Any = None, stats_path: Path | None = None):
        self.cfg = cfg
        self._bus, self._own_bus = bus, bus is None
        self._session: Any = None
        self._subs: list[Any] = []
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self.stats_path = stats_path
        hb = cfg.heartbeat
        self.hb_timeout_ns = heartbeat_timeout_ns(hb)
        self.hb = HeartbeatStats()
        self.bus_stats = BusStats()
        self._hb_counter = RollingCounter(16)
        self._hb_rejected: dict[str, int] = {}
        self.routes = [self._route(n, r) for n, r in cfg.routes.items()]
        self._by_id = {
            r.cfg.can_id + i: (r, i)
            for r in self.routes
            if r.cfg.direction == "from_can"
            for i in range(r.codec.n_ids)
        }
        self.state, self.cause = "starting", "no heartbeat from the far node yet"
        self._seen_far = False
        self._cause_kinds: tuple[str, ...] = ()
        self._last_t_ns = 0  # simulation time of the last sample from Zenoh
        self._status_pub: Any = None
        self._status_seq = 0
        self._started_ns = time.monotonic_ns()
        self._logged: set[str] = set()

    def _route(self, name: str, r: RouteConfig) -> _Route:
        codec = CODECS[r.codec]
        safe = r.safe if r.safe is not None else DEFAULT_SAFE.get(r.codec, "none")
        period = int(r.period) if r.period is not None else int(self.cfg.heartbeat.period)
        return _Route(
            name,
            r,
            codec,
            route_timeout_ns(r),
            safe,
            period,
            codec.decoder(),
            RollingCounter(codec.counter_bits),
        )

    # -- lifecycle ------------------------------------------------------------------------------

    def start(self) -> None:
        import can

        if self._bus is None:
            self._bus = can.Bus(**self.cfg.can)
        z = self.cfg.zenoh
        self._session = open_session(z.listen, z.connect)
        self._status_pub = self._session.declare_publisher(self.cfg.status_key)
        for r in self.routes:
            if r.cfg.direction == "from_can":
                r.publisher = stream_publisher(self._session, r.cfg.key)
            else:
                handler = self._subscriber(r)
                self._subs.append(self._session.declare_subscriber(r.cfg.key, handler))
        for target, name in ((self._rx_loop, "can-rx"), (self._supervise, "supervisor")):
            t = threading.Thread(target=target, name=f"bridge-{name}", daemon=True)
            t.start()
            self._threads.append(t)
        log.info(
            "bridge %s: %s, %d routes", self.cfg.name, self._bus.channel_info, len(self.routes)
        )

    def stop(self) -> None:
        if self._stop.is_set():
            return
        self._stop.set()
        for t in self._threads:
            t.join(timeout=2.0)
        for s in self._subs:
            s.undeclare()
        self._subs.clear()
        with self._lock:
            self._publish_status("stopped", "bridge stopped")
            self.write_stats()
        if self._session is not None:
            self._session.close()
        if self._own_bus and self._bus is not None:
            try:
                self._bus.shutdown()
            except Exception as e:  # the far end (a hub, a USB adapter) may be gone already
                log.warning("bridge %s: closing the CAN bus: %r", self.cfg.name, e)

    def __enter__(self) -> Bridge:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # -- CAN -> Zenoh ---------------------------------------------------------------------------

    def _rx_loop(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self._bus.recv(timeout=0.01)
            except Exception as e:  # any bus failure is counted; the loop must not die
                with self._lock:
                    self.bus_stats.bus_errors += 1
                    self._log_once("recv", f"CAN receive failed: {e!r}")
                self._stop.wait(0.01)
                continue
            if msg is None:
                continue
            try:
                with self._lock:
                    self._on_frame(msg, time.monotonic_ns())
            except Exception as e:  # a bug must not stop the bridge: count and log it
                with self._lock:
                    self.bus_stats.bus_errors += 1
                    self._log_once("internal", f"frame handling failed: {e!r}")

    def _on_frame(self, msg: Any, now: int) -> None:
        self.bus_stats.rx += 1
        self.bus_stats.rx_bytes += len(msg.data)
        if msg.is_error_frame:
            self.bus_stats.error_frames += 1
            return
        if msg.arbitration_id == self.cfg.heartbeat.rx_id:
            self._on_heartbeat(bytes(msg.data), now)
            return
        hit = self._by_id.get(msg.arbitration_id)
        if hit is None:
            self.bus_stats.unknown_id += 1
            self._log_once(
                f"id{msg.arbitration_id}", f"frame on unknown id {msg.arbitration_id:#x}"
            )
            return
        route, index = hit
        route.stats.frames += 1
        try:
            sample = route.feed(index, bytes(msg.data))
            if sample is None:
                return
            gaps = route.counter.accept(sample.seq)
        except FrameError as e:
            route.stats.rejected[e.reason] += 1
            self._log_once(f"{route.name}:{e.reason}", f"route {route.name}: dropped frame: {e}")
            return
        route.stats.gaps += gaps
        route.pub_seq += 1
        t_ns = sample.t_ns or self._last_t_ns
        route.publisher.put(to_wire(Sample(route.pub_seq, t_ns, sample.values)))
        route.stats.forwarded += 1
        route.stats.last_ns, route.stats.stale = now, False

    def _on_heartbeat(self, data: bytes, now: int) -> None:
        try:
            beat = c.unpack_heartbeat(data)
            if self.hb.lost:
                self._hb_counter.reset()  # a restarted node counts from 0 again
                for r in self.routes:
                    r.counter.reset()
            self.hb.gaps += self._hb_counter.accept(beat.counter)
        except FrameError as e:
            self._hb_rejected[e.reason] = self._hb_rejected.get(e.reason, 0) + 1
            self._log_once(f"hb:{e.reason}", f"heartbeat dropped: {e}")
            return
        self.hb.received += 1
        self.hb.last_ns, self.hb.far_state = now, beat.state
        if self.hb.lost:
            self.hb.lost = False
            if self._seen_far:
                self.hb.recovered_events += 1
                log.warning("bridge %s: heartbeat of the far node is back", self.cfg.name)
            self._seen_far = True

    # -- Zenoh -> CAN ---------------------------------------------------------------------------

    def _subscriber(self, route: _Route):
        def handler(zsample: Any) -> None:
            try:
                data = zsample.payload.to_bytes()
                with self._lock:
                    self._on_zenoh(route, data, time.monotonic_ns())
            except Exception as e:  # never let an exception into Zenoh's thread
                with self._lock:
                    self._log_once("zenoh", f"route {route.name}: {e!r}")

        return handler

    def _on_zenoh(self, route: _Route, data: bytes, now: int) -> None:
        sample = from_wire(route.wire_decoder, data, None, route.codec.n_values)
        if sample is None:
            route.stats.wire_rejected += 1
            return
        last = route.last
        if last is not None and not route.stats.stale and sample.seq <= last.seq:
            route.stats.wire_rejected += 1  # old or repeated; a publisher that restarts
            return  # after the stream went stale starts anew
        if last is not None and not route.stats.stale and sample.seq > last.seq + 1:
            route.stats.gaps += sample.seq - last.seq - 1
        route.last, route.stats.last_ns = sample, now
        self._last_t_ns = sample.t_ns
        route.stats.stale = False
        if self.hb.lost and route.safe != "none":
            return  # a command withheld: the supervisor sends the safe value instead
        self._send_route(route, sample, None)
        route.stats.forwarded += 1

    def _send_route(self, route: _Route, sample: Sample, safe: float | str | None) -> None:
        route.tx_counter += 1
        out = Sample(route.tx_counter, sample.t_ns, sample.values)
        try:
            frames = route.codec.encode(out, safe)
        except FrameError as e:
            route.stats.rejected[e.reason] += 1
            self._log_once(f"{route.name}:enc", f"route {route.name}: cannot encode: {e}")
            return
        for offset, payload in frames:
            self._send(route.cfg.can_id + offset, payload, route.cfg.extended)
            route.stats.frames += 1

    def _send(self, can_id: int, data: bytes, extended: bool) -> None:
        import can

        fd = len(data) > 8
        msg = can.Message(
            arbitration_id=can_id, data=data, is_extended_id=extended, is_fd=fd, bitrate_switch=fd
        )
        try:
            self._bus.send(msg, timeout=0.05)
            self.bus_stats.tx += 1
            self.bus_stats.tx_bytes += len(data)
        except Exception as e:  # a full queue or a bus-off: counted, the link goes on
            self.bus_stats.bus_errors += 1
            self._log_once("send", f"CAN send failed: {e!r}")

    # -- supervision ----------------------------------------------------------------------------

    def _supervise(self) -> None:
        hb = self.cfg.heartbeat
        tick = min(max(int(hb.period) // 10, 500_000), 5_000_000) / 1e9
        next_hb = next_stats = time.monotonic_ns()
        while not self._stop.wait(tick):
            now = time.monotonic_ns()
            with self._lock:
                if now >= next_hb:
                    state = c.STATE_SAFE if self.state == "safe" else c.STATE_OPERATIONAL
                    self._send(
                        hb.tx_id, c.pack_heartbeat(hb.node, state, self.hb.sent), hb.extended
                    )
                    self.hb.sent += 1
                    next_hb = max(next_hb + int(hb.period), now - int(hb.period))
                self._check(now)
                if now >= next_stats:
                    next_stats = now + int(self.cfg.stats_period)
                    self._publish_status(self.state, self.cause)
                    self.write_stats()

    def _check(self, now: int) -> None:
        """Far heartbeat, stale streams, safe values; publishes a status on every change."""
        hb = self.hb
        if not hb.lost and hb.last_ns is not None and now - hb.last_ns > self.hb_timeout_ns:
            hb.lost = True
            hb.lost_events += 1
            hb.detect_ms.append((now - hb.last_ns) / 1e6)
        causes: dict[str, str] = {}  # what is wrong -> the text for the simulation
        if hb.lost and self._seen_far:
            age_ms = (now - (hb.last_ns or now)) / 1e6
            causes["heartbeat"] = (
                f"heartbeat lost: nothing on {self.cfg.heartbeat.rx_id:#x} for {age_ms:.1f} ms "
                f"(timeout {self.hb_timeout_ns / 1e6:g} ms)"
            )
        for r in self.routes:
            s = r.stats
            if s.last_ns is not None and not s.stale and now - s.last_ns > r.timeout_ns:
                s.stale, s.stale_events = True, s.stale_events + 1
            if s.stale:
                what = "command" if r.cfg.direction == "to_can" else "data"
                causes[r.name] = (
                    f"stale {what} on {r.name} ({r.cfg.key}): nothing for "
                    f"{(now - (s.last_ns or now)) / 1e6:.1f} ms "
                    f"(timeout {r.timeout_ns / 1e6:g} ms)"
                )
            safe_due = s.stale or (hb.lost and self._seen_far)
            if r.cfg.direction == "to_can" and safe_due and r.safe != "none":
                if now >= r.next_safe_ns:
                    r.next_safe_ns = now + r.safe_period_ns
                    self._send_route(r, r.last or Sample(0, 0, (0.0,) * r.codec.n_values), r.safe)
                    s.safe_sent += 1
        if causes:
            state, cause = "safe", "; ".join(causes.values())
        elif self._seen_far:
            state, cause = "ok", "heartbeat and all streams fresh"
        else:
            state, cause = "starting", "no heartbeat from the far node yet"
        kinds = tuple(causes)
        if state != self.state or kinds != self._cause_kinds:
            self._cause_kinds = kinds
            (log.warning if state == "safe" else log.info)(
                "bridge %s: %s: %s", self.cfg.name, state, cause
            )
            self._publish_status(state, cause)

    def _publish_status(self, state: str, cause: str) -> None:
        """JSON on status_key: state, the cause text, and `causes` by what is wrong
        ('heartbeat' or a route name), so a simulation can tell a lost node from a stream
        that only waits for its first command."""
        self.state, self.cause = state, cause
        if self._status_pub is None:
            return
        self._status_seq += 1
        msg = {
            "bridge": self.cfg.name,
            "seq": self._status_seq,
            "state": state,
            "cause": cause,
            "causes": list(self._cause_kinds) if state == "safe" else [],
            "stats": self.stats(),  # so a simulation can put them into its run's manifest
        }
        self._status_pub.put(json.dumps(msg))

    # -- statistics -----------------------------------------------------------------------------

    def stats(self) -> dict[str, Any]:
        """Everything the bridge counted, as JSON-ready data."""
        with self._lock:
            return {
                "bridge": self.cfg.name,
                "state": self.state,
                "cause": self.cause,
                "uptime_s": round((time.monotonic_ns() - self._started_ns) / 1e9, 3),
                "bus": self.bus_stats.as_dict(),
                "heartbeat": {**self.hb.as_dict(), "rejected": dict(self._hb_rejected)},
                "routes": {
                    r.name: {
                        "key": r.cfg.key,
                        "can_id": r.cfg.can_id,
                        "direction": r.cfg.direction,
                        "codec": r.codec.name,
                        **r.stats.as_dict(),
                    }
                    for r in self.routes
                },
            }

    def write_stats(self) -> None:
        if self.stats_path is None:
            return
        tmp = self.stats_path.with_suffix(".tmp")
        tmp.write_text(json.dumps(self.stats(), indent=1))
        tmp.replace(self.stats_path)

    def _log_once(self, key: str, text: str) -> None:
        if key not in self._logged:
            self._logged.add(key)
            log.warning(
                "bridge %s: %s (counted from now on, not logged again)", self.cfg.name, text
            )
