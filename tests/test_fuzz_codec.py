"""Fuzzing the wire codec: every decoder, on random and mutated payloads, raises only DecodeError."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from wary.controller.wire import codec
from wary.controller.wire.errors import DecodeError

from tests.support.fuzzing import DECODERS, fuzz_settings, mutated_bytes

finite = st.floats(-1e3, 1e3, allow_nan=False)
text = st.text(max_size=12)
vec3 = st.lists(finite, min_size=3, max_size=3)
stamp = st.floats(0, 2e9, allow_nan=False)


@st.composite
def valid_payloads(draw) -> bytes:
    kind = draw(st.integers(0, 6))
    if kind == 0:
        return codec.encode_pose_stamped(codec.PoseStamped(draw(vec3), [0, 0, 0, 1], draw(stamp), draw(text)))
    if kind == 1:
        n = draw(st.integers(0, 6))
        return codec.encode_joint_state(
            codec.JointState(tuple(draw(text) for _ in range(n)), [draw(finite) for _ in range(n)],
                             stamp=draw(stamp), frame_id=draw(text))
        )
    if kind == 2:
        return codec.encode_operating_state(
            codec.OperatingState(draw(st.sampled_from(["ENABLED", "DISABLED", "FAULT"])), draw(st.booleans()),
                                 draw(st.booleans()), draw(stamp)))
    if kind == 3:
        return codec.encode_string_stamped(codec.StringStamped(draw(text), draw(stamp), draw(text)))
    if kind == 4:
        dets = tuple(
            codec.Detection(draw(text), draw(vec3), np.abs(draw(vec3)), score=draw(st.floats(0, 1)), id=draw(text))
            for _ in range(draw(st.integers(0, 3)))
        )
        return codec.encode_detections(codec.DetectionArray(dets, draw(stamp), draw(text)))
    if kind == 6:
        n = draw(st.integers(0, 4))
        return codec.encode_path(codec.TimedPath([draw(vec3) for _ in range(n)], [draw(stamp) for _ in range(n)],
                                                 stamp=draw(stamp), frame_id=draw(text)))
    return codec.encode_string(draw(text))


def decode_all(payload) -> None:
    for decode in DECODERS:
        try:
            decode(payload)
        except DecodeError:
            pass


@fuzz_settings(400)
@given(st.binary(max_size=160), st.booleans())
def test_random_bytes_raise_only_decode_error(data, with_header):
    decode_all((codec.CDR_LE_HEADER if with_header else b"") + data)


@fuzz_settings(600)
@given(valid_payloads().flatmap(mutated_bytes))
def test_mutated_messages_raise_only_decode_error(payload):
    decode_all(payload)


@given(st.sampled_from([None, 3, "text", 1.5, [0, 1, 0, 0], bytearray(b"\x00\x01"), memoryview(b"\x00")]))
def test_non_bytes_raise_only_decode_error(value):
    decode_all(value)


def test_fuzzer_reaches_deep_decoding():
    """Not every mutation is rejected: mutated payloads still decode (the fuzz reaches past the header)."""
    base = codec.encode_pose_stamped(codec.PoseStamped([0.1, 0.2, 0.3], stamp=5.0, frame_id="PSM1_base"))
    flipped = bytearray(base)
    flipped[-3] ^= 0x01  # inside the quaternion's w
    assert codec.decode_pose_stamped(bytes(flipped)).frame_id == "PSM1_base"
