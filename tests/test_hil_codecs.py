"""CAN codecs of the HIL link: the struct fast path decodes the same frames as the DBC (cantools),
classical poses are delivered only complete and consistent, every corruption is a FrameError."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.hil import codecs as fast
from cosim.hil.dbc import DbcCodec, check_dbc, load_dbc
from cosim.hil.errors import FrameError

DBC = DbcCodec()
SETTINGS = settings(max_examples=300, derandomize=True, database=None, deadline=None)
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
# inside the classical fixed-point ranges with a margin (the DBC's [min|max] are inclusive ends)
positions = st.floats(min_value=-134.0, max_value=134.0)
angles = st.floats(min_value=-13.4, max_value=13.4)
classic_pose = st.tuples(positions, positions, positions, angles, angles, angles)
u8, u32, u64 = (st.integers(0, 2**n - 1) for n in (8, 32, 64))


def flip(data: bytes, bit: int) -> bytes:
    b = bytearray(data)
    b[bit // 8] ^= 1 << (bit % 8)
    return bytes(b)


def test_reference_dbc_fits_the_codecs():
    assert check_dbc(load_dbc()) == []
    assert load_dbc().get_message_by_name("POSE_FD").is_fd


def test_golden_command_frame():
    """Pins the byte layout: mode 0, counter 3, 0.1234568 rad = 1234568 counts, 16-bit check."""
    frame = fast.pack_command(fast.MODE_POSITION, 3, 0.1234568)
    assert frame[:6].hex() == "000388d61200"
    assert frame == DBC.pack_command(fast.MODE_POSITION, 3, 0.1234568)


@SETTINGS
@given(u32, u64, st.tuples(*[finite] * 6))
def test_pose_fd_struct_equals_dbc(seq, t_ns, values):
    frame = fast.pack_pose_fd(seq, t_ns, values)
    assert len(frame) == 64
    assert frame == DBC.pack_pose_fd(seq, t_ns, values)
    assert fast.unpack_pose_fd(frame) == DBC.unpack_pose_fd(frame) == (seq, t_ns, values, 0)


@SETTINGS
@given(u8, classic_pose)
def test_classic_pose_struct_equals_dbc(counter, values):
    frames = fast.pack_pose_classic(counter, values)
    assert frames == DBC.pack_pose_classic(counter, values)
    asm = fast.PoseAssembler()
    assert [asm.feed(i, f) for i, f in enumerate(frames[:3])] == [None] * 3
    sample = asm.feed(3, frames[3])
    assert sample is not None and sample.seq == counter
    via_dbc = [v for i in range(3) for v in DBC.unpack_pose_part(i, frames[i])[1:]]
    assert list(sample.values) == via_dbc
    # quantisation: half a count (0.5 um, 0.05 urad) plus round-off
    for got, want, q in zip(sample.values, values, [1e-6] * 3 + [1e-7] * 3, strict=True):
        assert abs(got - want) <= q / 2 + 1e-15 * max(1.0, abs(want))


@SETTINGS
@given(st.sampled_from([0, 1, 2]), u8, st.floats(-200.0, 200.0))
def test_command_struct_equals_dbc(mode, counter, value):
    frame = fast.pack_command(mode, counter, value)
    assert frame == DBC.pack_command(mode, counter, value)
    assert fast.unpack_command(frame) == DBC.unpack_command(frame)
    cmd = fast.unpack_command(frame)
    scale = {0: fast.ANGLE_SCALE, 1: fast.TORQUE_SCALE, 2: math.inf}[mode]
    assert cmd.mode == mode and cmd.counter == counter
    assert cmd.value == 0.0 if mode == 2 else abs(cmd.value - value) <= scale / 2 * 1.000001


@SETTINGS
@given(
    u8,
    st.sampled_from([0, 1, 2]),
    st.floats(-200.0, 200.0),
    st.integers(0, 255),
    st.sampled_from([0, 1, 2, 3]),
    st.integers(0, 65535),
)
def test_feedback_and_heartbeat_struct_equal_dbc(counter, status, pos, node, state, hb):
    fb = fast.pack_feedback(counter, status, pos)
    assert fb == DBC.pack_feedback(counter, status, pos)
    assert fast.unpack_feedback(fb) == DBC.unpack_feedback(fb)
    beat = fast.pack_heartbeat(node, state, hb)
    assert beat == DBC.pack_heartbeat(node, state, hb)
    assert fast.unpack_heartbeat(beat) == DBC.unpack_heartbeat(beat) == (node, state, hb)


@SETTINGS
@given(st.integers(0, 64 * 8 - 1))
def test_pose_fd_any_bit_flip_is_rejected(bit):
    frame = fast.pack_pose_fd(1, 2, (0.1, 0.2, 0.3, 0.4, 0.5, 0.6))
    for decode in (fast.unpack_pose_fd, DBC.unpack_pose_fd):
        with pytest.raises(FrameError) as e:
            decode(flip(frame, bit))
        assert e.value.reason == "crc"


@pytest.mark.parametrize(
    "decode",
    [
        fast.unpack_command,
        fast.unpack_feedback,
        fast.unpack_heartbeat,
        DBC.unpack_command,
        DBC.unpack_feedback,
        DBC.unpack_heartbeat,
    ],
)
def test_drive_frames_reject_flips_and_short_dlc(decode):
    frame = {
        "command": fast.pack_command(0, 1, 0.5),
        "feedback": fast.pack_feedback(1, 0, 0.5),
        "heartbeat": fast.pack_heartbeat(1, 1, 7),
    }[decode.__name__.split("_")[1]]
    for bit in range(64):
        with pytest.raises(FrameError) as e:
            decode(flip(frame, bit))
        assert e.value.reason in ("crc", "format")
    with pytest.raises(FrameError) as e:
        decode(frame[:7])
    assert e.value.reason == "dlc"


def classic(counter=5, values=(0.1, -0.2, 0.3, 0.01, -0.02, 0.03)):
    return fast.pack_pose_classic(counter, values)


def test_classic_pose_parts_in_any_order_then_commit():
    asm = fast.PoseAssembler()
    parts = classic()
    for i in (2, 0, 1):
        assert asm.feed(i, parts[i]) is None
    assert asm.feed(3, parts[3]).values[1] == pytest.approx(-0.2, abs=1e-6)


@pytest.mark.parametrize(
    ("case", "reason"),
    [
        ("missing part", "incomplete"),
        ("part of another pose", "counter"),
        ("flipped value bit", "crc"),
        ("commit of another pose", "counter"),
        ("short commit", "dlc"),
        ("wrong part count", "format"),
    ],
)
def test_classic_pose_inconsistent_is_never_delivered(case, reason):
    asm = fast.PoseAssembler()
    a, b = classic(5), classic(6, (1.0, 1.0, 1.0, 0.5, 0.5, 0.5))
    feeds = {
        "missing part": [(0, a[0]), (2, a[2]), (3, a[3])],
        "part of another pose": [(0, a[0]), (1, a[1]), (2, a[2]), (3, b[3])],
        "flipped value bit": [(0, a[0]), (1, flip(a[1], 40)), (2, a[2]), (3, a[3])],
        "commit of another pose": [(0, b[0]), (1, b[1]), (2, b[2]), (3, a[3])],
        "short commit": [(0, a[0]), (1, a[1]), (2, a[2]), (3, a[3][:5])],
        "wrong part count": [(0, a[0]), (1, a[1]), (2, a[2]), (3, a[3][:1] + b"\x04" + a[3][2:])],
    }[case]
    with pytest.raises(FrameError) as e:
        for index, data in feeds:
            assert asm.feed(index, data) is None
    assert e.value.reason == reason
    # the assembler is usable again: the next complete pose comes through
    for i, f in enumerate(b):
        out = asm.feed(i, f)
    assert out is not None and out.seq == 6


def test_classic_pose_mixed_parts_of_two_poses_are_dropped():
    """Part 0 of pose 5, then parts of pose 6 restart the assembly: pose 5 never appears."""
    asm = fast.PoseAssembler()
    a, b = classic(5), classic(6)
    asm.feed(0, a[0])
    asm.feed(1, b[1])
    with pytest.raises(FrameError):
        asm.feed(3, a[3])
    assert asm.dropped == 1


@pytest.mark.parametrize("value", [135.0, -135.0, math.nan, math.inf])
def test_classic_pose_out_of_range_is_refused_when_encoding(value):
    with pytest.raises(FrameError) as e:
        fast.pack_pose_classic(0, (value, 0, 0, 0, 0, 0))
    assert e.value.reason in ("range", "value")


def test_pose_fd_non_finite_value_is_rejected():
    frame = fast.pack_pose_fd(1, 2, (math.nan, 0, 0, 0, 0, 0))
    with pytest.raises(FrameError) as e:
        fast.unpack_pose_fd(frame)
    assert e.value.reason == "value"
