"""The link's wire format: exact round trip, strict rejection, a decoder that never raises."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.links import wire
from cosim.links.wire import Decoder, Flag, Kind, WireError, decode, encode

FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)


@given(
    kind=st.sampled_from(list(Kind)),
    seq=st.integers(0, 2**64 - 1),
    t_ns=st.integers(-(2**63), 2**63 - 1),
    values=st.lists(FLOATS, max_size=40),
    flags=st.sampled_from([Flag.NONE, Flag.LAST]),
)
def test_every_message_round_trips_bit_for_bit(kind, seq, t_ns, values, flags):
    msg = decode(encode(kind, seq, t_ns, values, flags))
    assert (msg.kind, msg.seq, msg.t_ns, msg.flags) == (kind, seq, t_ns, flags)
    sent = np.asarray(values, dtype=float)
    assert msg.values.tobytes() == sent.astype("<f8").tobytes()  # NaN payloads included


def test_layout_is_the_documented_little_endian_header():
    data = encode(Kind.SAMPLE, 7, 34_483_000, [1.5, -2.0])
    assert len(data) == wire.HEADER_SIZE + 16 == 40
    assert data[:2] == b"AF" and data[2] == 1 and data[3] == Kind.SAMPLE
    assert struct.unpack_from("<HHQq", data, 4) == (0, 2, 7, 34_483_000)
    assert struct.unpack_from("<2d", data, 24) == (1.5, -2.0)


@pytest.mark.parametrize(
    ("mutate", "reason"),
    [
        (lambda b: b[:10], "short"),
        (lambda b: b"XX" + b[2:], "magic"),
        (lambda b: b[:2] + b"\x02" + b[3:], "version"),
        (lambda b: b[:3] + b"\x09" + b[4:], "kind"),
        (lambda b: b[:4] + b"\x04\x00" + b[6:], "flags"),
        (lambda b: b[:-1], "length"),
        (lambda b: b + b"\x00" * 8, "length"),
        (lambda b: b[:6] + b"\x03\x00" + b[8:], "length"),
    ],
)
def test_malformed_messages_are_rejected_with_their_reason(mutate, reason):
    bad = mutate(encode(Kind.SAMPLE, 1, 0, [1.0, 2.0]))
    with pytest.raises(WireError) as info:
        decode(bad)
    assert info.value.reason == reason
    dec = Decoder("test")
    assert dec.decode(bad) is None
    assert dec.errors == {reason: 1} and dec.accepted == 0


def test_wrong_count_for_the_key_and_stale_seq_are_counted():
    dec = Decoder("test")
    assert dec.decode(encode(Kind.SAMPLE, 1, 0, [1.0]), expect_count=2) is None
    assert dec.decode(encode(Kind.SAMPLE, 5, 0, [1.0]), key="k") is not None
    assert dec.decode(encode(Kind.SAMPLE, 5, 1, [1.0]), key="k") is None
    assert dec.decode(encode(Kind.SAMPLE, 6, 1, [1.0]), key="k") is not None
    assert dec.errors == {"count": 1, "seq": 1} and dec.accepted == 2


def test_encoder_refuses_what_the_format_cannot_carry():
    with pytest.raises(ValueError, match="uint64"):
        encode(Kind.SAMPLE, -1, 0)
    with pytest.raises(ValueError, match="int64"):
        encode(Kind.SAMPLE, 0, 2**63)
    with pytest.raises(ValueError, match="at most"):
        encode(Kind.SAMPLE, 0, 0, np.zeros(wire.MAX_VALUES + 1))
    with pytest.raises(ValueError, match="flag"):
        encode(Kind.SAMPLE, 0, 0, flags=8)


@settings(max_examples=600)
@given(st.binary(max_size=200))
def test_decoder_never_raises_on_arbitrary_bytes(data):
    dec = Decoder("fuzz")
    msg = dec.decode(data, expect_count=None)
    assert (msg is None) == (dec.rejected == 1)


@settings(max_examples=400)
@given(
    st.binary(min_size=wire.HEADER_SIZE, max_size=wire.HEADER_SIZE),
    st.binary(max_size=64),
    st.integers(0, 12),
)
def test_decoder_never_raises_on_headers_that_look_valid(header, tail, count):
    # Force magic and version right, so the fuzzing reaches the kind, flags and length checks.
    data = b"AF\x01" + header[3:6] + struct.pack("<H", count) + header[8:] + tail
    dec = Decoder("fuzz")
    msg = dec.decode(data, expect_count=count if tail else None)
    if msg is not None:
        assert msg.values.size == count and len(data) == wire.HEADER_SIZE + 8 * count


def test_the_reserved_kind_2_is_rejected():
    """2 was EVENT: never sent (events travel as samples), rejected like any unknown kind."""
    data = bytearray(encode(Kind.SAMPLE, 1, 0, [1.0]))
    data[3] = 2
    with pytest.raises(WireError, match="unknown kind 2"):
        decode(bytes(data))
    assert 2 not in {int(k) for k in Kind}


def test_keys_carry_version_and_run_and_refuse_wildcards():
    run = wire.run_id("pbvs split", "a1")
    assert run == "pbvs_split.a1"
    assert wire.sample_key(run, "camera") == "afp-cosim/v1/pbvs_split.a1/out/camera"
    assert wire.request_key(run, "camera", "computer2").endswith("/req/camera/computer2")
    assert wire.alive_key(run, "computer1").endswith("/alive/computer1")
    assert wire.run_prefix(run) == "afp-cosim/v1/pbvs_split.a1/**"
    for bad in ("a/b", "*", "$x", "", "a?b", "a#"):
        with pytest.raises(ValueError):
            wire.sample_key(run, bad)
