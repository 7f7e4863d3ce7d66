"""The exchange of one partition: numbered output samples served to, and fetched from, peers.

Why numbered by `get_outputs` call, not by time: every partition runs the same Gauss-Seidel
schedule (cosim.links.partition), so the m-th `get_outputs` call on a proxy corresponds to the
m-th call on the real unit in the other process, whatever the algorithm does at initialisation
or at the stop instant. A proxy's outputs are fetched only when the master actually reads them
(cosim.units.remote.LazyOutputs), so a 1 ms plant read by a 29 Hz camera crosses the link 29
times per second, and nothing in here needs to know the read rule.

Protocol (cosim.links.wire): the reader publishes REQUEST(seq=m) on `req/<unit>/<reader>`; the
owner answers with SAMPLE(seq=m, t_ns, crossing values..., wall ns) on `out/<unit>` as soon
as call m has happened (at once if it already has). The trailing wall-clock value only feeds
the latency statistics; it never reaches a unit. A request for m also tells the owner that the
reader will never ask for anything below m - 1 (the master holds only a unit's current and
previous outputs), so the owner's history stays short.

Threads: `produced`/`fetch` run on the master's thread; `on_message` on the transport's
receive thread. One lock guards the tables; a condition wakes a waiting `fetch`.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from cosim.errors import LinkError, LinkTimeout
from cosim.links import wire
from cosim.links.wire import Decoder, Kind
from cosim.time import to_s


@dataclass
class Crossing:
    """One unit whose outputs cross: its owner, the crossing ports (sizes), who reads it."""

    unit: str
    owner: str
    ports: list[tuple[str, int]]
    readers: list[str]

    @property
    def size(self) -> int:
        return sum(n for _, n in self.ports)


class PeerLost(LinkError):
    """A peer partition is gone: `partition` names it, `last_common_ns` the last instant both
    sides reached (None if unknown), `how` what was seen (liveliness lost, stopped, ...)."""

    final_state = "peer_lost"

    def __init__(self, partition: str, how: str, last_common_ns: int | None):
        self.partition = partition
        self.how = how
        self.last_common_ns = last_common_ns
        when = f" (last common instant t = {to_s(last_common_ns):.9g} s)" if last_common_ns else ""
        super().__init__(f"peer partition {partition!r} lost: {how}{when}")


@dataclass
class Stats:
    """Counters for the manifest."""

    sent: int = 0
    bytes_sent: int = 0
    received: int = 0
    bytes_received: int = 0
    latencies_ns: list[int] = field(default_factory=list)  # SAMPLE produced -> arrived
    by_unit: dict[str, list[int]] = field(default_factory=dict)

    def as_dict(self) -> dict:
        def pct(values: list[int]) -> dict:
            if not values:
                return {"n": 0}
            a = np.asarray(values) / 1e6
            return {
                "n": len(values),
                "p50_ms": float(np.percentile(a, 50)),
                "p99_ms": float(np.percentile(a, 99)),
            }

        return {
            "messages_sent": self.sent,
            "bytes_sent": self.bytes_sent,
            "messages_received": self.received,
            "bytes_received": self.bytes_received,
            "latency": pct(self.latencies_ns),
            "latency_by_unit": {u: pct(v) for u, v in self.by_unit.items()},
        }


class Exchange:
    """Serves this partition's crossing outputs and fetches the peers' (see module docstring)."""

    def __init__(
        self,
        part: str,
        run: str,
        crossings: list[Crossing],
        send: Callable[[str, bytes], None],
        wait_s: float = 60.0,
    ):
        self.part = part
        self.run = run
        self.send_raw = send
        self.wait_s = wait_s
        self.served = {c.unit: c for c in crossings if c.owner == part}
        self.wanted = {c.unit: c for c in crossings if c.owner != part and part in c.readers}
        self.decoder = Decoder(f"link {part}")
        self.stats = Stats()
        self.now_ns: int | None = None  # the latest instant this partition reached
        self.peer_ns: dict[str, int] = {}  # the latest instant heard from each peer
        self.lost: PeerLost | None = None
        self._lock = threading.Lock()
        self._cond = threading.Condition(self._lock)
        self._history: dict[str, dict[int, tuple[int, np.ndarray, int]]] = {
            u: {} for u in self.served
        }
        self._pending: dict[str, set[int]] = {u: set() for u in self.served}
        self._low: dict[str, dict[str, int]] = {
            u: {r: 0 for r in c.readers} for u, c in self.served.items()
        }
        self._received: dict[str, dict[int, np.ndarray]] = {u: {} for u in self.wanted}
        self._asked: dict[str, set[int]] = {u: set() for u in self.wanted}
        self._seq = 0

    # -- keys --------------------------------------------------------------------------------
    def subscriptions(self) -> list[str]:
        """The keys this partition listens on."""
        keys = [wire.sample_key(self.run, u) for u in self.wanted]
        for u, c in self.served.items():
            keys += [wire.request_key(self.run, u, r) for r in c.readers]
        return keys

    # -- the master's thread -----------------------------------------------------------------
    def produced(self, unit: str, m: int, t_ns: int, outputs: dict[str, np.ndarray]) -> None:
        """Call m of `unit.get_outputs()` returned `outputs` (at simulation time t_ns)."""
        self.check()
        c = self.served[unit]
        values = np.concatenate([np.asarray(outputs[p], float).reshape(-1) for p, _ in c.ports])
        wall = time.time_ns()
        with self._lock:
            self._note_time(t_ns)
            self._history[unit][m] = (t_ns, values, wall)
            if m in self._pending[unit]:
                self._pending[unit].discard(m)
                self._send_sample(unit, m)

    def fetch(self, unit: str, m: int) -> np.ndarray:
        """The values of call m of remote `unit` (waits for them; PeerLost/LinkError)."""
        c = self.wanted[unit]
        deadline = time.monotonic() + self.wait_s
        with self._cond:
            got = self._received[unit]
            if m not in got and m not in self._asked[unit]:
                self._asked[unit].add(m)
                self._send(wire.request_key(self.run, unit, self.part), Kind.REQUEST, m, [])
            while m not in got:
                if self.lost is not None:
                    raise self.lost
                left = deadline - time.monotonic()
                if left <= 0:
                    raise LinkTimeout(
                        f"no value of {unit} (partition {c.owner}) after {self.wait_s:g} s; "
                        "is the peer running the same scenario?"
                    )
                self._cond.wait(min(left, 0.05))
            values = got[m]
            for old in [k for k in got if k < m - 1]:
                del got[old]
                self._asked[unit].discard(old)
        return values

    def note_time(self, t_ns: int) -> None:
        with self._lock:
            self._note_time(t_ns)

    def _note_time(self, t_ns: int) -> None:
        if self.now_ns is None or t_ns > self.now_ns:
            self.now_ns = t_ns

    def check(self) -> None:
        """Raise PeerLost if a peer is gone (the master's thread calls this at every step)."""
        if self.lost is not None:
            raise self.lost

    # -- the receive thread ------------------------------------------------------------------
    def on_message(self, key: str, data: bytes) -> None:
        """A message arrived on one of `subscriptions()`; malformed ones are counted, dropped."""
        msg = self.decoder.decode(data)
        if msg is None:
            return
        parts = key.split("/")
        with self._cond:
            self.stats.received += 1
            self.stats.bytes_received += len(data)
            if msg.kind == Kind.SAMPLE and len(parts) >= 5 and parts[3] == "out":
                self._on_sample(parts[4], msg, len(data))
            elif msg.kind == Kind.REQUEST and len(parts) >= 6 and parts[3] == "req":
                self._on_request(parts[4], parts[5], msg)
            else:
                self.decoder.errors["unexpected"] += 1

    def _on_sample(self, unit: str, msg: wire.Message, n: int) -> None:
        c = self.wanted.get(unit)
        if c is None or msg.values.size != c.size + 1:
            self.decoder.errors["count"] += 1
            return
        arrived = time.time_ns()
        self._peer_time(c.owner, msg.t_ns)
        lat = arrived - int(msg.values[-1])
        self.stats.latencies_ns.append(lat)
        self.stats.by_unit.setdefault(unit, []).append(lat)
        self._received[unit][msg.seq] = msg.values[:-1].copy()
        self._cond.notify_all()

    def _on_request(self, unit: str, reader: str, msg: wire.Message) -> None:
        c = self.served.get(unit)
        if c is None or reader not in c.readers:
            self.decoder.errors["unexpected"] += 1
            return
        self._peer_time(reader, msg.t_ns)
        m = msg.seq
        low = self._low[unit]
        low[reader] = max(low[reader], m - 1)
        history = self._history[unit]
        if m in history:
            self._send_sample(unit, m)
        else:
            self._pending[unit].add(m)
        floor = min(low.values())
        for old in [k for k in history if k < floor]:
            del history[old]

    def _peer_time(self, peer: str, t_ns: int) -> None:
        if t_ns > self.peer_ns.get(peer, -(2**63)):
            self.peer_ns[peer] = t_ns

    # -- sending (lock held) -------------------------------------------------------------------
    def _send_sample(self, unit: str, m: int) -> None:
        t_ns, values, wall = self._history[unit][m]
        payload = np.append(values, float(wall))
        self._send(wire.sample_key(self.run, unit), Kind.SAMPLE, m, payload, t_ns)

    def _send(self, key: str, kind: Kind, seq: int, values, t_ns: int | None = None) -> None:
        t = t_ns if t_ns is not None else (self.now_ns or 0)
        data = wire.encode(kind, seq, t, values)
        self.stats.sent += 1
        self.stats.bytes_sent += len(data)
        self.send_raw(key, data)

    # -- peers -----------------------------------------------------------------------------------
    def peer_lost(self, partition: str, how: str) -> None:
        """The transport saw a peer go (liveliness) or stop (ABORT): wake and fail the master."""
        with self._cond:
            if self.lost is None:
                common = self.peer_ns.get(partition)
                if common is not None and self.now_ns is not None:
                    common = min(common, self.now_ns)
                self.lost = PeerLost(partition, how, common)
            self._cond.notify_all()
