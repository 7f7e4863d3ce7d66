"""The Zenoh side of a partition: session, liveliness, handshake, messages, orderly close.

Session: peer mode, explicit `listen`/`connect` endpoints from the scenario, multicast and
gossip scouting off (nothing is discovered, nothing answers on other interfaces), a configured
lease (a hung peer is lost after about one lease), a short connect retry so either side may
start first, and mutual TLS when the scenario names certificates (cosim.links.security).

Lifecycle (ZenohLink owns the session; always `close()`, also after a failure, or the
interpreter can hang at exit with callbacks still declared)::

    link = ZenohLink(layout, part, run, exchange)
    link.open()                 session, liveliness token, subscribers
    link.handshake(digest)      wait for every peer (timeout, message), compare fingerprints
    ... the master runs; the exchange sends through link.send ...
    link.finish(t_ns, failed)   DONE or ABORT, then serve peers until they are done too
    link.close()

A peer whose liveliness token goes away before its DONE, or that sends ABORT, is lost: the
exchange wakes the master, which stops with PeerLost.
"""

from __future__ import annotations

import json
import sys
import threading
import time
from typing import Any

from cosim.errors import LinkError, LinkTimeout
from cosim.links import wire
from cosim.links.exchange import Exchange
from cosim.links.wire import Flag, Kind
from cosim.scenario.partitions import Layout, is_loopback, parse_endpoint


def session_config(layout: Layout, part: str, run: str) -> dict[str, Any]:
    """The Zenoh configuration of partition `part` (JSON-able)."""
    z = layout.link.zenoh
    lease_ms = max(1, z.lease // 1_000_000)
    cfg: dict[str, Any] = {
        "mode": "peer",
        "listen": {"endpoints": list(z.listen.get(part, []))},
        "connect": {
            "endpoints": list(z.connect.get(part, [])),
            "timeout_ms": 100,  # then keep retrying in the background (0: never retry)
            "exit_on_failure": False,
            "retry": {"period_init_ms": 100, "period_max_ms": 100, "period_increase_factor": 1.0},
        },
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
        "transport": {
            "link": {"tx": {"lease": lease_ms, "keep_alive": 4}},
            # a connect to a hung peer (its kernel still accepts) must not hold close() for
            # the default 10 s: give up the handshake after about one lease
            "unicast": {"open_timeout": max(lease_ms, 500), "accept_timeout": max(lease_ms, 500)},
        },
    }
    if z.tls is not None:
        from cosim.links.security import tls_config

        cfg["transport"]["link"]["tls"] = tls_config(layout, part)
    if z.access_control:
        from cosim.links.security import access_control

        cfg["access_control"] = access_control(layout, run)
    return cfg


def plain_tcp_warnings(layout: Layout) -> list[str]:
    """Plain tcp/ endpoints off loopback: traffic anyone on the network can read and forge."""
    out = []
    z = layout.link.zenoh
    for table in (z.listen, z.connect):
        for endpoints in table.values():
            for text in endpoints:
                proto, host, _ = parse_endpoint(text)
                if proto in ("tcp", "udp") and not is_loopback(host):
                    out.append(
                        f"warning: {text} is plain {proto.upper()} off loopback: unencrypted and "
                        "unauthenticated; use tls/ endpoints with `link.zenoh.tls`"
                    )
    return out


class ZenohLink:
    """One partition's Zenoh session (see the module docstring)."""

    def __init__(self, layout: Layout, part: str, exchange: Exchange):
        self.layout = layout
        self.part = part
        self.run = exchange.run
        self.exchange = exchange
        self.peers = [p for p in layout.partitions if p != part]
        self.session: Any = None
        self._publishers: dict[str, Any] = {}
        self._declared: list[Any] = []
        self._lock = threading.Lock()
        self._present: set[str] = set()
        self._hello: dict[str, tuple[str, bool]] = {}
        self._done: set[str] = set()
        self._changed = threading.Condition()

    # -- opening ---------------------------------------------------------------------------
    def open(self) -> None:
        import zenoh

        for text in plain_tcp_warnings(self.layout):
            print(text, file=sys.stderr)
        conf = zenoh.Config.from_json5(json.dumps(session_config(self.layout, self.part, self.run)))
        try:
            self.session = zenoh.open(conf)
        except Exception as e:  # zenoh.ZError: bad endpoint, port in use, bad certificate
            raise LinkError(f"partition {self.part}: cannot open the Zenoh session: {e}") from e
        remote = zenoh.Locality.REMOTE
        s = self.session
        for key in self.exchange.subscriptions():
            self._declared.append(s.declare_subscriber(key, self._on_data, allowed_origin=remote))
        for peer in self.peers:
            ctl = wire.control_key(self.run, peer)
            self._declared.append(
                s.declare_subscriber(ctl, self._on_control, allowed_origin=remote)
            )
        alive = wire.alive_pattern(self.run)
        self._declared.append(
            s.liveliness().declare_subscriber(alive, self._on_alive, history=True)
        )
        self._declared.append(s.liveliness().declare_token(wire.alive_key(self.run, self.part)))

    def send(self, key: str, data: bytes) -> None:
        """Publish one message (reliable, not batched: latency matters more than throughput)."""
        pub = self._publishers.get(key)
        if pub is None:
            import zenoh

            with self._lock:
                pub = self._publishers.get(key)
                if pub is None:
                    pub = self.session.declare_publisher(
                        key,
                        congestion_control=zenoh.CongestionControl.BLOCK,
                        reliability=zenoh.Reliability.RELIABLE,
                        express=True,
                    )
                    self._publishers[key] = pub
        pub.put(data)

    # -- callbacks (receive threads) -------------------------------------------------------
    def _on_data(self, sample) -> None:
        self.exchange.on_message(str(sample.key_expr), sample.payload.to_bytes())

    def _on_control(self, sample) -> None:
        msg = self.exchange.decoder.decode(sample.payload.to_bytes())
        if msg is None:
            return
        peer = str(sample.key_expr).rsplit("/", 1)[-1]
        with self._changed:
            if msg.kind == Kind.HELLO:
                fingerprint = "".join(f"{int(v):04x}" for v in msg.values[:4])
                self._hello[peer] = (fingerprint, bool(msg.flags & Flag.LAST))
            elif msg.kind == Kind.DONE:
                self._done.add(peer)
            elif msg.kind == Kind.ABORT:
                self._done.add(peer)
                self.exchange.peer_lost(peer, f"it stopped at t = {msg.t_ns / 1e9:.9g} s")
            self._changed.notify_all()

    def _on_alive(self, sample) -> None:
        import zenoh

        peer = str(sample.key_expr).rsplit("/", 1)[-1]
        if peer == self.part or peer not in self.peers:
            return
        with self._changed:
            if sample.kind == zenoh.SampleKind.PUT:
                self._present.add(peer)
            else:
                self._present.discard(peer)
                if peer not in self._done:
                    self.exchange.peer_lost(
                        peer, "its liveliness token went away (process ended or lease expired)"
                    )
            self._changed.notify_all()

    # -- handshake -------------------------------------------------------------------------
    def handshake(self, fingerprint: str, wait_s: float) -> float:
        """Wait for every peer and agree on the fingerprint. Returns the seconds waited.

        HELLO(flag LAST = "I have your HELLO") is repeated every 100 ms until every peer has
        acknowledged ours; a different fingerprint means another scenario or stop time."""
        t0 = time.monotonic()
        told = False
        chunks = [int(fingerprint[i : i + 4], 16) for i in range(0, 16, 4)]
        while True:
            with self._changed:
                got = {p: h for p, h in self._hello.items() if p in self.peers}
                acked = all(got.get(p, ("", False))[1] for p in self.peers)
            for peer, (theirs, _) in got.items():
                if theirs != fingerprint:
                    raise LinkError(
                        f"partition {peer} runs a different scenario or stop time "
                        f"(fingerprint {theirs}, here {fingerprint})"
                    )
            seen = len(got) == len(self.peers)
            flags = Flag.LAST if seen else Flag.NONE
            self.send(
                wire.control_key(self.run, self.part), wire.encode(Kind.HELLO, 0, 0, chunks, flags)
            )
            if seen and acked:
                return time.monotonic() - t0
            waited = time.monotonic() - t0
            if self.exchange.lost is not None:
                raise self.exchange.lost
            if waited > wait_s:
                missing = [p for p in self.peers if p not in got]
                raise LinkTimeout(
                    f"partition {self.part}: no answer from {', '.join(missing) or 'peers'} "
                    f"within {wait_s:g} s; start it with `cosim run SCENARIO --part NAME`"
                )
            if not told and waited > 1.0:
                told = True
                missing = [p for p in self.peers if p not in got]
                where = self.layout.link.zenoh
                ends = where.listen.get(self.part, []) + where.connect.get(self.part, [])
                print(
                    f"[{self.part}] waiting for partition {', '.join(missing)} "
                    f"({', '.join(ends)}; up to {wait_s:g} s)",
                    file=sys.stderr,
                    flush=True,
                )
            with self._changed:
                self._changed.wait(0.1)

    # -- ending ----------------------------------------------------------------------------
    def finish(self, t_ns: int, failed: bool, wait_s: float) -> None:
        """Tell the peers we are done (or stopped) and serve them until they are done too."""
        kind = Kind.ABORT if failed else Kind.DONE
        try:
            self.send(wire.control_key(self.run, self.part), wire.encode(kind, 0, t_ns))
        except Exception:  # the session may already be broken; closing is what matters now
            return
        if failed:
            return
        deadline = time.monotonic() + wait_s
        with self._changed:
            while time.monotonic() < deadline:
                if all(p in self._done or p not in self._present for p in self.peers):
                    break
                if self.exchange.lost is not None:
                    break
                self._changed.wait(0.1)

    def close(self) -> None:
        """Undeclare everything and close the session; never raises."""
        for item in reversed(self._declared):
            try:
                item.undeclare()
            except Exception:  # noqa: BLE001 - best effort: the session closes anyway
                pass
        self._declared.clear()
        for pub in self._publishers.values():
            try:
                pub.undeclare()
            except Exception:  # noqa: BLE001
                pass
        self._publishers.clear()
        if self.session is not None:
            try:
                self.session.close()
            except Exception:  # noqa: BLE001
                pass
            self.session = None
