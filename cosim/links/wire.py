"""The link's wire format and key expressions (version 1).

One message is a fixed 24-byte little-endian header followed by `count` float64 values::

    offset size  field
    0      2     magic    b"AF"
    2      1     version  WIRE_VERSION (1); a breaking change bumps it and the key segment
    3      1     kind     Kind: SAMPLE, HELLO, DONE, ABORT, REQUEST (2 is reserved)
    4      2     flags    Flag bits; undefined bits must be 0
    6      2     count    number of float64 values that follow (the length of the payload)
    8      8     seq      uint64, per publisher, +1 per message (gaps are visible)
    16     8     t_ns     int64 simulation time in nanoseconds (cosim.time), never wall clock
    24     8*n   values   float64, little-endian

Why this shape: every field is fixed-size, so a message encodes/decodes with one `struct` call
(< 1 us) and the CAN bridge (cosim.hil) can put the same header in front of a pose; the
simulation time travels as the integer the master uses, so both sides agree on the instant bit
for bit; float64 values round-trip exactly. The total length must equal 24 + 8 * count: a
truncated or padded message is rejected, not guessed at.

Decoding never raises out of `Decoder.decode`: a malformed message is counted (by reason),
logged once per reason, and dropped; `decode()` is the strict function that raises WireError.

Key expressions carry the version and the run id, so two runs on one network never mix:
``afp-cosim/v1/<run>/<channel>/<name>``, e.g. ``afp-cosim/v1/pbvs_split/out/camera``.
"""

from __future__ import annotations

import logging
import re
import struct
from collections import Counter
from dataclasses import dataclass
from enum import IntEnum, IntFlag

import numpy as np

from cosim.errors import LinkError

MAGIC = b"AF"
WIRE_VERSION = 1
HEADER = struct.Struct("<2sBBHHQq")
HEADER_SIZE = HEADER.size  # 24
MAX_VALUES = 0xFFFF
KEY_ROOT = "afp-cosim"

_log = logging.getLogger(__name__)


class Kind(IntEnum):
    """What a message is. SAMPLE: a unit's crossing outputs at t_ns; HELLO: a partition is
    ready (t_ns: its start time); DONE: a partition finished at t_ns; ABORT: a partition
    stopped early at t_ns (values: reason code); REQUEST: a reader asks for the SAMPLE
    numbered seq (t_ns: the reader's current time).

    2 was EVENT and is reserved (decoders reject it): events are units (cosim.units.events),
    so their `raised`/`at` travel as SAMPLEs, fetched where the master reads them in the
    global step order. That order is what puts an event at its exact instant on every
    computer, a stop included (cosim.links.partition); a pushed EVENT message would need its
    own ordering against the samples (Zenoh may reorder across keys and priorities) and
    would say nothing the samples do not."""

    SAMPLE = 1
    HELLO = 3
    DONE = 4
    ABORT = 5
    REQUEST = 6


class Flag(IntFlag):
    """Flag bits. LAST: the publisher sends nothing more on this key in this run."""

    NONE = 0
    LAST = 1


_KNOWN_FLAGS = int(Flag.LAST)
_KINDS = {int(k) for k in Kind}


class WireError(LinkError, ValueError):
    """A message that is not a valid version-1 message; `reason` is a short counter key."""

    def __init__(self, reason: str, detail: str):
        self.reason = reason
        super().__init__(f"malformed message ({reason}): {detail}")


@dataclass(frozen=True)
class Message:
    """One decoded message. `values` is a read-only float64 vector (a view of the payload)."""

    kind: Kind
    seq: int
    t_ns: int
    values: np.ndarray
    flags: Flag = Flag.NONE


def encode(kind: Kind, seq: int, t_ns: int, values=(), flags: Flag | int = Flag.NONE) -> bytes:
    """Encode one message. ValueError on values the format cannot carry (too many, or
    seq/t_ns out of range), so a bad message is refused by the sender, not by the peer."""
    data = np.ascontiguousarray(values, dtype="<f8").reshape(-1)
    if data.size > MAX_VALUES:
        raise ValueError(f"at most {MAX_VALUES} values per message, got {data.size}")
    if not 0 <= seq < 2**64:
        raise ValueError(f"seq must be a uint64, got {seq}")
    if not -(2**63) <= t_ns < 2**63:
        raise ValueError(f"t_ns must be an int64, got {t_ns}")
    if int(flags) & ~_KNOWN_FLAGS:
        raise ValueError(f"undefined flag bits {int(flags) & ~_KNOWN_FLAGS:#x}")
    head = HEADER.pack(MAGIC, WIRE_VERSION, int(kind), int(flags), data.size, seq, t_ns)
    return head + data.tobytes()


def decode(data: bytes | bytearray | memoryview, expect_count: int | None = None) -> Message:
    """Decode one message or raise WireError naming what is wrong.

    `expect_count`: the number of values the receiver expects on this key (None: any)."""
    buf = bytes(data)
    if len(buf) < HEADER_SIZE:
        raise WireError("short", f"{len(buf)} bytes, the header alone is {HEADER_SIZE}")
    magic, version, kind, flags, count, seq, t_ns = HEADER.unpack_from(buf)
    if magic != MAGIC:
        raise WireError("magic", f"starts with {magic!r}, expected {MAGIC!r}")
    if version != WIRE_VERSION:
        raise WireError("version", f"version {version}, this side speaks {WIRE_VERSION}")
    if kind not in _KINDS:
        raise WireError("kind", f"unknown kind {kind}")
    if flags & ~_KNOWN_FLAGS:
        raise WireError("flags", f"undefined flag bits {flags & ~_KNOWN_FLAGS:#x}")
    if len(buf) != HEADER_SIZE + 8 * count:
        raise WireError("length", f"{len(buf)} bytes for {count} values")
    if expect_count is not None and count != expect_count:
        raise WireError("count", f"{count} values, expected {expect_count}")
    values = np.frombuffer(buf, dtype="<f8", count=count, offset=HEADER_SIZE)
    return Message(Kind(kind), seq, t_ns, values, Flag(flags))


class Decoder:
    """Decodes received messages without ever raising: bad ones are counted and dropped.

    `errors` counts rejected messages by reason ('short', 'magic', 'length', ..., 'seq' for a
    sequence number that did not increase); each reason is logged once, then only counted."""

    def __init__(self, name: str = "link"):
        self.name = name
        self.errors: Counter[str] = Counter()
        self.accepted = 0
        self._last_seq: dict[str, int] = {}

    def decode(
        self, data, expect_count: int | None = None, key: str | None = None
    ) -> Message | None:
        """The message, or None if it is malformed (or, with `key`, a repeated/old seq)."""
        try:
            msg = decode(data, expect_count)
        except WireError as e:
            self._reject(e.reason, str(e))
            return None
        except Exception as e:  # a decoder must never take the receiver down
            self._reject("internal", f"{type(e).__name__}: {e}")
            return None
        if key is not None:
            last = self._last_seq.get(key)
            if last is not None and msg.seq <= last:
                self._reject("seq", f"{key}: seq {msg.seq} after {last}")
                return None
            self._last_seq[key] = msg.seq
        self.accepted += 1
        return msg

    @property
    def rejected(self) -> int:
        return sum(self.errors.values())

    def _reject(self, reason: str, text: str) -> None:
        if not self.errors[reason]:
            _log.warning("%s: dropped a %s", self.name, text)
        self.errors[reason] += 1


# -- key expressions ---------------------------------------------------------------------------
_CHUNK = re.compile(r"^[A-Za-z0-9_.\-]+$")


def check_chunk(text: str, what: str = "key chunk") -> str:
    """A key-expression chunk: letters, digits, '_', '-', '.'; never '*', '$', '?', '#', '/'."""
    if not isinstance(text, str) or not _CHUNK.match(text):
        raise ValueError(f"{what} {text!r}: use letters, digits, '_', '-' or '.'")
    return text


def run_id(scenario: str, tag: str = "") -> str:
    """The run id of a scenario: its name, plus a tag when two runs share one network."""
    name = re.sub(r"[^A-Za-z0-9_.\-]", "_", scenario) or "run"
    return f"{name}.{check_chunk(tag, 'run tag')}" if tag else name


def key(run: str, channel: str, *names: str) -> str:
    """``afp-cosim/v1/<run>/<channel>/<name>[/<name>...]`` with every chunk checked."""
    parts = [check_chunk(run, "run id"), check_chunk(channel, "channel")]
    parts += [check_chunk(n) for n in names]
    return f"{KEY_ROOT}/v{WIRE_VERSION}/" + "/".join(parts)


def sample_key(run: str, unit: str) -> str:
    """Where a unit's crossing outputs are published (one message per step)."""
    return key(run, "out", unit)


def request_key(run: str, unit: str, reader: str) -> str:
    """Where partition `reader` asks for numbered samples of `unit` (cosim.links.exchange)."""
    return key(run, "req", unit, reader)


def control_key(run: str, partition: str) -> str:
    """HELLO / DONE / ABORT of one partition."""
    return key(run, "ctl", partition)


def alive_key(run: str, partition: str) -> str:
    """The liveliness token of one partition (peer loss detection)."""
    return key(run, "alive", partition)


def alive_pattern(run: str) -> str:
    """Every partition's liveliness token of one run: ``.../alive/*``."""
    return f"{KEY_ROOT}/v{WIRE_VERSION}/{check_chunk(run, 'run id')}/alive/*"


def run_prefix(run: str) -> str:
    """Every key of one run: ``afp-cosim/v1/<run>/**`` (for access-control rules)."""
    return f"{KEY_ROOT}/v{WIRE_VERSION}/{check_chunk(run, 'run id')}/**"
