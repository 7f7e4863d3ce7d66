"""Fuzzing every CAN decoder of the HIL link: arbitrary bytes and mutated valid frames either
decode or raise FrameError; no other exception may escape (it would kill a bridge thread).

The suite runs a few thousand examples in total with a fixed seed. The large run:
    AFP_HIL_FUZZ_EXAMPLES=100000 .venv/bin/python -m pytest -q tests/test_hil_fuzz.py
spreads that total over the decoders below (>= 100 000 generated inputs in all).
"""

from __future__ import annotations

import os

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cosim.hil import codecs as fast
from cosim.hil.dbc import DbcCodec
from cosim.hil.errors import FrameError
from cosim.hil.zenoh_io import from_wire
from cosim.links import wire

DBC = DbcCodec()
WIRE = wire.Decoder("fuzz")
TOTAL = int(os.environ.get("AFP_HIL_FUZZ_EXAMPLES", "4000"))


def _assembler_feed(frames: list[tuple[int, bytes]]) -> None:
    asm = fast.PoseAssembler()
    for index, data in frames:
        try:
            asm.feed(index, data)
        except FrameError:
            pass


DECODERS = {
    "struct pose_fd": fast.unpack_pose_fd,
    "dbc pose_fd": DBC.unpack_pose_fd,
    "struct command": fast.unpack_command,
    "dbc command": DBC.unpack_command,
    "struct feedback": fast.unpack_feedback,
    "dbc feedback": DBC.unpack_feedback,
    "struct heartbeat": fast.unpack_heartbeat,
    "dbc heartbeat": DBC.unpack_heartbeat,
    "dbc pose part": lambda data: DBC.unpack_pose_part(data[0] % 3 if data else 0, data),
    # the bridge's Zenoh input (link wire format): never raises, a bad message is None
    "zenoh wire": lambda data: from_wire(WIRE, data, "fuzz/key", 1),
}
VALID = {
    "pose_fd": fast.pack_pose_fd(7, 123, (0.1, 0.2, 0.3, 0.4, 0.5, 0.6)),
    "command": fast.pack_command(fast.MODE_POSITION, 1, 0.25),
    "feedback": fast.pack_feedback(1, 0, 0.25),
    "heartbeat": fast.pack_heartbeat(2, 1, 9),
    "part": fast.pack_pose_classic(3, (0.1, 0.2, 0.3, 0.01, 0.02, 0.03))[0],
    "wire": wire.encode(wire.Kind.SAMPLE, 7, 123, (0.5,)),
}
# all decoders share TOTAL; the assembler test takes a double share (sequences of frames)
PER = max(50, -(-TOTAL // (len(DECODERS) + 2)))  # ceil: the shares add up to TOTAL
FUZZ = settings(
    max_examples=PER,
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=list(HealthCheck),
)


@st.composite
def mutated(draw, base: bytes) -> bytes:
    """A valid frame with flipped bits, a changed length, or overwritten bytes."""
    data = bytearray(base)
    for _ in range(draw(st.integers(0, 4))):
        op = draw(st.sampled_from(["flip", "set", "cut", "grow"]))
        if op == "flip" and data:
            i = draw(st.integers(0, len(data) * 8 - 1))
            data[i // 8] ^= 1 << (i % 8)
        elif op == "set" and data:
            data[draw(st.integers(0, len(data) - 1))] = draw(st.integers(0, 255))
        elif op == "cut":
            del data[draw(st.integers(0, len(data))) :]
        elif op == "grow":
            data += draw(st.binary(max_size=8))
    return bytes(data)


def frames_for(name: str):
    base = VALID["part" if "part" in name else name.split()[1]]
    return st.one_of(
        st.binary(max_size=72), st.binary(min_size=len(base), max_size=len(base)), mutated(base)
    )


@pytest.mark.parametrize("name", list(DECODERS))
def test_decoder_raises_only_frame_error(name):
    decode = DECODERS[name]

    @FUZZ
    @given(frames_for(name))
    def run(data):
        try:
            decode(data)
        except FrameError:
            pass

    run()


def _frame_lists():
    good = [(i, f) for i, f in enumerate(fast.pack_pose_classic(4, (0.5,) * 6))]
    item = st.one_of(
        st.tuples(st.integers(-2, 5), st.binary(max_size=12)),
        st.sampled_from(good),
        st.sampled_from(good).flatmap(lambda g: st.tuples(st.just(g[0]), mutated(g[1]))),
    )
    return st.lists(item, max_size=12)


@settings(FUZZ, max_examples=2 * PER)
@given(_frame_lists())
def test_pose_assembler_raises_only_frame_error(frames):
    _assembler_feed(frames)
