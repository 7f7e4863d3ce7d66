"""CAN frame layouts of the HIL link, packed with `struct` (the fast path).

The layouts are the messages of `afp_hil.dbc`; `cosim.hil.dbc` decodes the same frames with
cantools and the tests check that both paths agree bit for bit. The struct path exists for the
pose streams (500 Hz and more) where every microsecond per frame is bridge latency.

- POSE_FD (64 bytes, CAN FD): x y z rx ry rz as float64, seq u32, t_ns u64, CRC-32 of bytes
  0-59 (u32). Delivered when the length, CRC and values are good.
- Classical pose: three parts of 8 bytes (counter u8, two signed 28-bit fixed-point values:
  1 um for positions, 0.1 urad for angles) and a commit frame (counter u8, part count u8,
  reserved u16, CRC-32 of the three parts then commit bytes 0-3). `PoseAssembler` delivers a
  pose only when the commit finds all three parts with its own counter and the CRC matches.
- COMMAND, FEEDBACK, HEARTBEAT (8 bytes): a 16-bit check (low half of the CRC-32 of bytes 0-5)
  in bytes 6-7. A drive command carries a mode (position, torque, hold) and an int32 value.

All integers are little endian (Intel byte order in the DBC). Decoders raise only FrameError.
"""

from __future__ import annotations

import math
import struct
import zlib
from typing import NamedTuple

from cosim.hil.errors import FrameError

POSE_FD_LEN = 64
CLASSIC_LEN = 8
POSE_PARTS = 3
POSITION_SCALE = 1e-6  # m per count, classical pose positions
ANGLE_SCALE = 1e-7  # rad per count, classical pose angles and drive positions
TORQUE_SCALE = 1e-4  # N.m per count, drive torque commands

MODE_POSITION, MODE_TORQUE, MODE_HOLD = 0, 1, 2
STATUS_TRACKING, STATUS_HOLDING, STATUS_FAULT = 0, 1, 2
STATE_BOOT, STATE_OPERATIONAL, STATE_SAFE, STATE_FAULT = 0, 1, 2, 3

_FD = struct.Struct("<6dIQ")
_FD_CRC = struct.Struct("<I")
_CMD = struct.Struct("<BBi")
_HB = struct.Struct("<BBHH")
_CHECK = struct.Struct("<H")
_COMMIT = struct.Struct("<BBHI")
_I28_MAX = (1 << 27) - 1
_MASK28 = (1 << 28) - 1
_I32_MIN, _I32_MAX = -(1 << 31), (1 << 31) - 1


class Sample(NamedTuple):
    """One value vector crossing the bridge: what the Zenoh wire format carries.

    `seq` counts samples of one stream; `t_ns` is the sender's time in integer nanoseconds
    (0 when the frame does not carry one); `values` are float64.
    """

    seq: int
    t_ns: int
    values: tuple[float, ...]
    flags: int = 0


class Command(NamedTuple):
    """A drive command: mode (MODE_*), rolling counter, position (rad) or torque (N.m)."""

    mode: int
    counter: int
    value: float


class Feedback(NamedTuple):
    """A drive's measured position (rad) with its rolling counter and status (STATUS_*)."""

    counter: int
    status: int
    position: float


class Heartbeat(NamedTuple):
    """A node's heartbeat: node id, state (STATE_*) and a 16-bit rolling counter."""

    node: int
    state: int
    counter: int


def _check16(head: bytes) -> bytes:
    return _CHECK.pack(zlib.crc32(head) & 0xFFFF)


def _verify16(data: bytes) -> None:
    if len(data) != CLASSIC_LEN:
        raise FrameError("dlc", f"{len(data)} bytes, expected {CLASSIC_LEN}")
    if data[6:8] != _check16(data[:6]):
        raise FrameError("crc", "16-bit check of bytes 0-5 does not match")


def _fixed(value: float, scale: float, lo: int, hi: int) -> int:
    if not math.isfinite(value):
        raise FrameError("value", f"{value!r} is not finite")
    raw = round(value / scale)
    if not lo <= raw <= hi:
        raise FrameError("range", f"{value!r} does not fit ({lo * scale:g} .. {hi * scale:g})")
    return raw


# -- CAN FD pose -----------------------------------------------------------------------------


def pack_pose_fd(seq: int, t_ns: int, values: tuple[float, ...] | list[float]) -> bytes:
    """The 64-byte POSE_FD frame of a 6D pose."""
    head = _FD.pack(*values, seq & 0xFFFFFFFF, t_ns & 0xFFFFFFFFFFFFFFFF)
    return head + _FD_CRC.pack(zlib.crc32(head))


def unpack_pose_fd(data: bytes) -> Sample:
    """Decode POSE_FD; FrameError on a wrong length, a CRC mismatch or a non-finite value."""
    if len(data) != POSE_FD_LEN:
        raise FrameError("dlc", f"{len(data)} bytes, expected {POSE_FD_LEN}")
    if zlib.crc32(data[:60]) != _FD_CRC.unpack_from(data, 60)[0]:
        raise FrameError("crc", "CRC-32 of bytes 0-59 does not match")
    *values, seq, t_ns = _FD.unpack_from(data)
    if not all(map(math.isfinite, values)):
        raise FrameError("value", "non-finite pose component")
    return Sample(seq, t_ns, tuple(values))


# -- classical multi-frame pose --------------------------------------------------------------

_PART_SCALES: tuple[tuple[float, float], ...] = (
    (POSITION_SCALE, POSITION_SCALE),
    (POSITION_SCALE, ANGLE_SCALE),
    (ANGLE_SCALE, ANGLE_SCALE),
)


def pack_pose_classic(counter: int, values: tuple[float, ...] | list[float]) -> list[bytes]:
    """Three 8-byte parts and the commit frame of a 6D pose (fixed point, 1 um / 0.1 urad)."""
    counter &= 0xFF
    parts = []
    for i, (sa, sb) in enumerate(_PART_SCALES):
        a = _fixed(values[2 * i], sa, -_I28_MAX - 1, _I28_MAX) & _MASK28
        b = _fixed(values[2 * i + 1], sb, -_I28_MAX - 1, _I28_MAX) & _MASK28
        parts.append((counter | a << 8 | b << 36).to_bytes(8, "little"))
    head = _COMMIT.pack(counter, POSE_PARTS, 0, 0)[:4]
    commit = head + _FD_CRC.pack(zlib.crc32(b"".join(parts) + head))
    return parts + [commit]


def _signed28(raw: int) -> int:
    return raw - (1 << 28) if raw & (1 << 27) else raw


def _part_values(index: int, part: bytes) -> tuple[float, float]:
    v = int.from_bytes(part, "little")
    sa, sb = _PART_SCALES[index]
    return _signed28(v >> 8 & _MASK28) * sa, _signed28(v >> 36) * sb


class PoseAssembler:
    """Reassembles classical-CAN poses; one per route (it keeps the parts seen so far).

    `feed(index, data)`: index 0-2 are the parts, 3 the commit. A part with a new counter
    starts a new pose (an unfinished one is dropped and counted in `dropped`). The commit
    ends the assembly either way: it delivers the pose, or raises FrameError when a part is
    missing (incomplete), carries another counter (counter), or the CRC fails (crc).
    """

    FRAMES = POSE_PARTS + 1

    def __init__(self) -> None:
        self._parts: list[bytes | None] = [None] * POSE_PARTS
        self._counter: int | None = None
        self.dropped = 0

    def feed(self, index: int, data: bytes) -> Sample | None:
        if len(data) != CLASSIC_LEN:
            raise FrameError("dlc", f"{len(data)} bytes, expected {CLASSIC_LEN}")
        if not 0 <= index <= POSE_PARTS:
            raise FrameError("unknown_id", f"frame index {index} of a classical pose")
        if index < POSE_PARTS:
            if self._counter is not None and data[0] != self._counter:
                self.dropped += any(p is not None for p in self._parts)
                self._parts = [None] * POSE_PARTS
            self._counter = data[0]
            self._parts[index] = bytes(data)
            return None
        parts, counter = self._parts, self._counter
        self._parts, self._counter = [None] * POSE_PARTS, None
        return self._commit(parts, counter, bytes(data))

    @staticmethod
    def _commit(parts: list[bytes | None], counter: int | None, data: bytes) -> Sample:
        c, frames, _, crc = _COMMIT.unpack(data)
        if frames != POSE_PARTS:
            raise FrameError("format", f"commit announces {frames} parts, expected {POSE_PARTS}")
        if counter is not None and counter != c:
            raise FrameError("counter", f"parts carry counter {counter}, commit {c}")
        if any(p is None for p in parts):
            missing = [i for i, p in enumerate(parts) if p is None]
            raise FrameError("incomplete", f"commit {c} without part(s) {missing}")
        body = b"".join(p for p in parts if p is not None)
        if zlib.crc32(body + data[:4]) != crc:
            raise FrameError("crc", f"CRC-32 of pose {c} does not match")
        values: list[float] = []
        for i, p in enumerate(parts):
            assert p is not None
            values.extend(_part_values(i, p))
        return Sample(c, 0, tuple(values))


# -- drive command, feedback, heartbeat ------------------------------------------------------


def pack_command(mode: int, counter: int, value: float) -> bytes:
    """COMMAND: position in 0.1 urad, torque in 0.1 mN.m, or hold (value ignored)."""
    if mode == MODE_POSITION:
        raw = _fixed(value, ANGLE_SCALE, _I32_MIN, _I32_MAX)
    elif mode == MODE_TORQUE:
        raw = _fixed(value, TORQUE_SCALE, _I32_MIN, _I32_MAX)
    elif mode == MODE_HOLD:
        raw = 0
    else:
        raise FrameError("format", f"unknown command mode {mode}")
    head = _CMD.pack(mode, counter & 0xFF, raw)
    return head + _check16(head)


def unpack_command(data: bytes) -> Command:
    _verify16(data)
    mode, counter, raw = _CMD.unpack_from(data)
    if mode == MODE_POSITION:
        return Command(mode, counter, raw * ANGLE_SCALE)
    if mode == MODE_TORQUE:
        return Command(mode, counter, raw * TORQUE_SCALE)
    if mode == MODE_HOLD:
        return Command(mode, counter, 0.0)
    raise FrameError("format", f"unknown command mode {mode}")


def pack_feedback(counter: int, status: int, position: float) -> bytes:
    head = _CMD.pack(counter & 0xFF, status, _fixed(position, ANGLE_SCALE, _I32_MIN, _I32_MAX))
    return head + _check16(head)


def unpack_feedback(data: bytes) -> Feedback:
    _verify16(data)
    counter, status, raw = _CMD.unpack_from(data)
    if status > STATUS_FAULT:
        raise FrameError("format", f"unknown drive status {status}")
    return Feedback(counter, status, raw * ANGLE_SCALE)


def pack_heartbeat(node: int, state: int, counter: int) -> bytes:
    head = _HB.pack(node & 0xFF, state, counter & 0xFFFF, 0)
    return head + _check16(head)


def unpack_heartbeat(data: bytes) -> Heartbeat:
    _verify16(data)
    node, state, counter, _ = _HB.unpack_from(data)
    if state > STATE_FAULT:
        raise FrameError("format", f"unknown node state {state}")
    return Heartbeat(node, state, counter)
