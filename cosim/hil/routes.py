"""Route codecs: how one Zenoh sample becomes CAN frames and back, by the name a bridge file uses.

A route codec adapts a frame layout of `cosim.hil.codecs` to the bridge's Sample (seq, t_ns,
float64 values): how many consecutive CAN ids it occupies, the frame length (more than 8 bytes
needs CAN FD), which directions make sense, and what its safe value is. Decoders are made per
route (`decoder()`), since a multi-frame pose keeps its parts between frames.

    codec             ids  bytes  values                       directions   safe
    pose_fd           1    64     x y z rx ry rz               both         none
    pose_classic      4    8      x y z rx ry rz (1 um/0.1 urad) both       none
    position_command  1    8      position (rad)               to_can       hold, or a position
    torque_command    1    8      torque (N.m)                 to_can       zero, or a torque
    feedback          1    8      position (rad), status       from_can     -
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from cosim.hil import codecs as c
from cosim.hil.codecs import Sample
from cosim.hil.errors import FrameError

Frames = list[tuple[int, bytes]]  # (id offset from the route's can_id, payload)
Feed = Callable[[int, bytes], Sample | None]


@dataclass(frozen=True)
class RouteCodec:
    """One codec as routes use it; `encode(sample, safe)` gives the frames to send."""

    name: str
    n_ids: int
    length: int
    n_values: int
    directions: tuple[str, ...]
    safe_values: tuple[str, ...]
    encode: Callable[[Sample, float | str | None], Frames]
    decoder: Callable[[], Feed]
    counter_bits: int  # width of the rolling counter the frames carry (gap detection)


def _pose_fd_encode(s: Sample, safe: float | str | None) -> Frames:
    return [(0, c.pack_pose_fd(s.seq, s.t_ns, s.values))]


def _pose_fd_decoder() -> Feed:
    return lambda index, data: c.unpack_pose_fd(data)


def _pose_classic_encode(s: Sample, safe: float | str | None) -> Frames:
    return list(enumerate(c.pack_pose_classic(s.seq, s.values)))


def _pose_classic_decoder() -> Feed:
    return c.PoseAssembler().feed


def _command(mode: int) -> Callable[[Sample, float | str | None], Frames]:
    def encode(s: Sample, safe: float | str | None) -> Frames:
        if safe == "hold":
            return [(0, c.pack_command(c.MODE_HOLD, s.seq, 0.0))]
        if safe == "zero":
            return [(0, c.pack_command(mode, s.seq, 0.0))]
        value = float(safe) if safe is not None and safe != "none" else s.values[0]
        return [(0, c.pack_command(mode, s.seq, value))]

    return encode


def _command_decoder() -> Feed:
    def feed(index: int, data: bytes) -> Sample:
        cmd = c.unpack_command(data)
        return Sample(cmd.counter, 0, (cmd.value, float(cmd.mode)))

    return feed


def _feedback_decoder() -> Feed:
    def feed(index: int, data: bytes) -> Sample:
        fb = c.unpack_feedback(data)
        return Sample(fb.counter, 0, (fb.position, float(fb.status)))

    return feed


def _never(s: Sample, safe: float | str | None) -> Frames:
    raise FrameError("format", "this codec is not sent by the bridge")


CODECS: dict[str, RouteCodec] = {
    r.name: r
    for r in (
        RouteCodec(
            "pose_fd",
            1,
            64,
            6,
            ("to_can", "from_can"),
            ("none",),
            _pose_fd_encode,
            _pose_fd_decoder,
            32,
        ),
        RouteCodec(
            "pose_classic",
            4,
            8,
            6,
            ("to_can", "from_can"),
            ("none",),
            _pose_classic_encode,
            _pose_classic_decoder,
            8,
        ),
        RouteCodec(
            "position_command",
            1,
            8,
            1,
            ("to_can",),
            ("hold", "none"),
            _command(c.MODE_POSITION),
            _command_decoder,
            8,
        ),
        RouteCodec(
            "torque_command",
            1,
            8,
            1,
            ("to_can",),
            ("zero", "none"),
            _command(c.MODE_TORQUE),
            _command_decoder,
            8,
        ),
        RouteCodec("feedback", 1, 8, 2, ("from_can",), (), _never, _feedback_decoder, 8),
    )
}
