"""The bridge's Zenoh side: one session configuration and the sample <-> wire translation.

Samples travel in the link wire format of `cosim.links.wire` (version 1, kind SAMPLE), so a
partition of the simulation reads a bridged drive exactly as it reads another partition. The
session is a peer with explicit endpoints and both multicast and gossip scouting off: the bridge
talks only to the endpoints its file names, on the interfaces it names.
"""

from __future__ import annotations

import json
from typing import Any

from cosim.hil.codecs import Sample
from cosim.links import wire


def to_wire(sample: Sample) -> bytes:
    """The wire message of a sample (the one place the bridge encodes for Zenoh)."""
    return wire.encode(wire.Kind.SAMPLE, sample.seq, sample.t_ns, sample.values)


def from_wire(decoder: wire.Decoder, data: bytes, key: str | None, n_values: int) -> Sample | None:
    """The sample in a wire message, or None (counted by `decoder`) when it is malformed,
    has the wrong number of values, or (with `key`) repeats an old sequence number."""
    msg = decoder.decode(data, expect_count=n_values, key=key)
    if msg is None or msg.kind != wire.Kind.SAMPLE:
        return None
    return Sample(msg.seq, msg.t_ns, tuple(float(v) for v in msg.values))


def open_session(listen: list[str], connect: list[str]) -> Any:
    """A Zenoh peer session on exactly these endpoints; close it (with callbacks declared, an
    unclosed session can hang the interpreter at exit)."""
    import zenoh

    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("listen/endpoints", json.dumps(list(listen)))
    conf.insert_json5("connect/endpoints", json.dumps(list(connect)))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/gossip/enabled", "false")
    conf.insert_json5("connect/timeout_ms", "-1")  # keep retrying a peer that is not up yet
    conf.insert_json5("connect/exit_on_failure", "false")
    # a restarted peer is found again within ~0.5 s
    conf.insert_json5("connect/retry", "{period_init_ms: 100, period_max_ms: 500}")
    return zenoh.open(conf)


def stream_publisher(session: Any, key: str) -> Any:
    """A publisher for a sample stream: sent at once (express, no batching delay), reliable,
    and blocking rather than dropping when the peer is slow (a lost command or measurement is
    a gap the other side counts; a short wait is not)."""
    import zenoh

    return session.declare_publisher(
        key,
        express=True,
        congestion_control=zenoh.CongestionControl.BLOCK,
        reliability=zenoh.Reliability.RELIABLE,
    )
