"""The DBC side of the codecs: the layouts as the CAN world writes them, decoded by cantools.

`afp_hil.dbc` (next to this module) is the reference description of every frame; a bridge
file may name its own DBC with the same message names (other ids, a real drive's layout of the
command). `DbcCodec` packs and unpacks through cantools and returns the same tuples as the
struct path in `cosim.hil.codecs`, so the tests can hold the two against each other and the
bridge can use cantools wherever its cost does not matter (commands, feedback, heartbeats).
"""

from __future__ import annotations

import zlib
from pathlib import Path
from typing import Any

import cantools
from cantools.database.can import Database, Message

from cosim.hil import codecs as fast
from cosim.hil.codecs import Command, Feedback, Heartbeat, Sample
from cosim.hil.errors import FrameError

DEFAULT_DBC = Path(__file__).with_name("afp_hil.dbc")
_POSE = ("X", "Y", "Z", "RX", "RY", "RZ")
_PARTS = (("X", "Y"), ("Z", "RX"), ("RY", "RZ"))
#: message name -> (length in bytes, CAN FD); what the bridge and the ECU rely on.
REQUIRED = {
    "POSE_FD": (64, True),
    "POSE_P1": (8, False),
    "POSE_P2": (8, False),
    "POSE_P3": (8, False),
    "POSE_COMMIT": (8, False),
    "COMMAND": (8, False),
    "FEEDBACK": (8, False),
    "HEARTBEAT": (8, False),
}
_COMMAND_VALUE = {fast.MODE_POSITION: "POSITION", fast.MODE_TORQUE: "TORQUE"}
#: the frames the struct path packs and unpacks: their layout must be the reference's
_FIXED_LAYOUT = ("POSE_FD", "POSE_P1", "POSE_P2", "POSE_P3", "POSE_COMMIT")
#: message -> the signals DbcCodec reads or writes (a drive's own layout may move the others)
_SIGNALS = {
    "COMMAND": ("MODE", "COUNTER", "POSITION", "TORQUE", "HOLD", "CRC"),
    "FEEDBACK": ("COUNTER", "STATUS", "POSITION", "CRC"),
    "HEARTBEAT": ("NODE", "STATE", "COUNTER", "RESERVED", "CRC"),
}
#: message -> (start bit, length) of the CRC: the check covers the bytes before it
_CRC_AT = {"COMMAND": (48, 16), "FEEDBACK": (48, 16), "HEARTBEAT": (48, 16)}


def load_dbc(path: str | Path = DEFAULT_DBC) -> Database:
    """Parse a DBC file (strict: overlapping signals and bad lengths are errors)."""
    db = cantools.database.load_file(str(path), database_format="dbc", strict=True)
    assert isinstance(db, Database)
    return db


def check_dbc(db: Database) -> list[str]:
    """What is missing or wrong in a DBC for the HIL codecs; empty when it fits.

    Besides names and lengths, the signals: a pose frame must have the reference layout (the
    struct path decodes it), a drive frame the signals DbcCodec uses and its CRC in the last
    two bytes. cantools parses a file cut inside a message's signal lines without complaint
    (the message then simply has fewer signals), so this is where a truncated DBC is caught."""
    problems = []
    names = {m.name: m for m in db.messages}
    reference = {m.name: m for m in _reference().messages}
    for name, (length, fd) in REQUIRED.items():
        m = names.get(name)
        if m is None:
            problems.append(f"message {name} missing")
            continue
        if m.length != length or bool(m.is_fd) != fd:
            kind = "CAN FD" if fd else "classical"
            problems.append(f"message {name}: {m.length} bytes, expected {length} ({kind})")
        if name in _FIXED_LAYOUT:
            have, want = _layout(m), _layout(reference[name])
            if have != want:
                problems.append(f"message {name}: signals {_diff(have, want)}")
            continue
        signals = {sig.name: sig for sig in m.signals}
        missing = [n for n in _SIGNALS[name] if n not in signals]
        if missing:
            problems.append(f"message {name}: signal(s) {', '.join(missing)} missing")
        crc = signals.get("CRC")
        if crc is not None and (crc.start, crc.length) != _CRC_AT[name]:
            start, n = _CRC_AT[name]
            problems.append(
                f"message {name}: CRC at bit {crc.start} ({crc.length} bits), "
                f"expected bit {start} ({n} bits)"
            )
    return problems


def _reference() -> Database:
    global _REFERENCE
    if _REFERENCE is None:
        _REFERENCE = load_dbc(DEFAULT_DBC)
    return _REFERENCE


_REFERENCE: Database | None = None


def _layout(m: Message) -> dict[str, tuple]:
    return {
        s.name: (s.start, s.length, s.byte_order, s.is_signed, s.scale, s.offset) for s in m.signals
    }


def _diff(have: dict[str, tuple], want: dict[str, tuple]) -> str:
    """The first differences, named: missing, unexpected, moved signals."""
    parts = [f"{n} missing" for n in want if n not in have]
    parts += [f"{n} unexpected" for n in have if n not in want]
    parts += [
        f"{n} is (start, length, order, signed, scale, offset) {have[n]}, expected {want[n]}"
        for n in want
        if n in have and have[n] != want[n]
    ]
    return "; ".join(parts[:3]) + ("; ..." if len(parts) > 3 else "")


class DbcCodec:
    """Pack and unpack the HIL frames through a cantools database; raises only FrameError."""

    def __init__(self, db: Database | None = None):
        self.db = db if db is not None else load_dbc()
        self._m: dict[str, Message] = {m.name: m for m in self.db.messages}

    def _decode(self, name: str, data: bytes) -> dict[str, Any]:
        m = self._m[name]
        if len(data) != m.length:
            raise FrameError("dlc", f"{name}: {len(data)} bytes, expected {m.length}")
        try:
            out = m.decode(bytes(data), decode_choices=False)
        except Exception as e:  # cantools raises several types for undecodable payloads
            raise FrameError("format", f"{name}: {e}") from e
        assert isinstance(out, dict)
        return out

    def _check16(self, name: str, data: bytes, crc: int) -> None:
        if zlib.crc32(bytes(data[:6])) & 0xFFFF != crc:
            raise FrameError("crc", f"{name}: 16-bit check of bytes 0-5 does not match")

    # -- poses ---------------------------------------------------------------------------------

    def pack_pose_fd(self, seq: int, t_ns: int, values: tuple[float, ...] | list[float]) -> bytes:
        sig: dict[str, Any] = dict(zip(_POSE, values, strict=True))
        sig.update(SEQ=seq & 0xFFFFFFFF, T_NS=t_ns & 0xFFFFFFFFFFFFFFFF, CRC=0)
        head = self._m["POSE_FD"].encode(sig, scaling=False)[:60]
        sig["CRC"] = zlib.crc32(head)
        return bytes(self._m["POSE_FD"].encode(sig, scaling=False))

    def unpack_pose_fd(self, data: bytes) -> Sample:
        s = self._decode("POSE_FD", data)
        if zlib.crc32(bytes(data[:60])) != s["CRC"]:
            raise FrameError("crc", "POSE_FD: CRC-32 of bytes 0-59 does not match")
        values = tuple(float(s[k]) for k in _POSE)
        if any(v != v or v in (float("inf"), float("-inf")) for v in values):
            raise FrameError("value", "non-finite pose component")
        return Sample(int(s["SEQ"]), int(s["T_NS"]), values)

    def pack_pose_classic(
        self, counter: int, values: tuple[float, ...] | list[float]
    ) -> list[bytes]:
        for v in values:
            fast._fixed(v, 1.0, -(2**62), 2**62)  # same non-finite rejection as the struct path
        frames = []
        for i, names in enumerate(_PARTS):
            sig = {
                "COUNTER": counter & 0xFF,
                **dict(zip(names, values[2 * i : 2 * i + 2], strict=True)),
            }
            try:
                frames.append(bytes(self._m[f"POSE_P{i + 1}"].encode(sig)))
            except Exception as e:  # cantools: value outside the signal's range
                raise FrameError("range", str(e)) from e
        head = bytes(
            self._m["POSE_COMMIT"].encode(
                {"COUNTER": counter & 0xFF, "FRAMES": 3, "RESERVED": 0, "CRC": 0}
            )
        )[:4]
        commit = {"COUNTER": counter & 0xFF, "FRAMES": 3, "RESERVED": 0}
        commit["CRC"] = zlib.crc32(b"".join(frames) + head)
        return frames + [bytes(self._m["POSE_COMMIT"].encode(commit))]

    def unpack_pose_part(self, index: int, data: bytes) -> tuple[int, float, float]:
        """Counter and the two scaled values of part `index` (0-2)."""
        s = self._decode(f"POSE_P{index + 1}", data)
        a, b = _PARTS[index]
        return int(s["COUNTER"]), float(s[a]), float(s[b])

    # -- drive frames --------------------------------------------------------------------------

    def pack_command(self, mode: int, counter: int, value: float) -> bytes:
        sig: dict[str, Any] = {"MODE": mode, "COUNTER": counter & 0xFF, "CRC": 0}
        if mode == fast.MODE_HOLD:
            sig["HOLD"] = 0
        elif mode in _COMMAND_VALUE:
            sig[_COMMAND_VALUE[mode]] = value
        else:
            raise FrameError("format", f"unknown command mode {mode}")
        head = bytes(self._m["COMMAND"].encode(sig, strict=False))[:6]
        sig["CRC"] = zlib.crc32(head) & 0xFFFF
        return bytes(self._m["COMMAND"].encode(sig, strict=False))

    def unpack_command(self, data: bytes) -> Command:
        if len(data) == 8 and data[0] not in (0, 1, 2):
            raise FrameError("format", f"unknown command mode {data[0]}")
        s = self._decode("COMMAND", data)
        self._check16("COMMAND", data, s["CRC"])
        mode = int(s["MODE"])
        value = 0.0 if mode == fast.MODE_HOLD else float(s[_COMMAND_VALUE[mode]])
        return Command(mode, int(s["COUNTER"]), value)

    def pack_feedback(self, counter: int, status: int, position: float) -> bytes:
        sig = {"COUNTER": counter & 0xFF, "STATUS": status, "POSITION": position, "CRC": 0}
        head = bytes(self._m["FEEDBACK"].encode(sig, strict=False))[:6]
        sig["CRC"] = zlib.crc32(head) & 0xFFFF
        return bytes(self._m["FEEDBACK"].encode(sig, strict=False))

    def unpack_feedback(self, data: bytes) -> Feedback:
        s = self._decode("FEEDBACK", data)
        self._check16("FEEDBACK", data, s["CRC"])
        if s["STATUS"] > fast.STATUS_FAULT:
            raise FrameError("format", f"unknown drive status {s['STATUS']}")
        return Feedback(int(s["COUNTER"]), int(s["STATUS"]), float(s["POSITION"]))

    def pack_heartbeat(self, node: int, state: int, counter: int) -> bytes:
        sig = {"NODE": node & 0xFF, "STATE": state, "COUNTER": counter & 0xFFFF}
        sig.update(RESERVED=0, CRC=0)
        head = bytes(self._m["HEARTBEAT"].encode(sig, strict=False))[:6]
        sig["CRC"] = zlib.crc32(head) & 0xFFFF
        return bytes(self._m["HEARTBEAT"].encode(sig, strict=False))

    def unpack_heartbeat(self, data: bytes) -> Heartbeat:
        s = self._decode("HEARTBEAT", data)
        self._check16("HEARTBEAT", data, s["CRC"])
        if s["STATE"] > fast.STATE_FAULT:
            raise FrameError("format", f"unknown node state {s['STATE']}")
        return Heartbeat(int(s["NODE"]), int(s["STATE"]), int(s["COUNTER"]))
