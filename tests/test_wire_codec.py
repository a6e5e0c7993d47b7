"""The wire codec: golden bytes, round trips, and fuzzing (only DecodeError may escape)."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from wary.controller.base.errors import InputError
from wary.controller.wire import codec, keys
from wary.controller.wire.errors import DecodeError

from tests.support.fuzzing import DECODERS


def test_pose_stamped_golden_bytes():
    msg = codec.PoseStamped([0.01, -0.02, -0.15], [0.0, 0.0, 0.0, 1.0], 1700000000.25, "PSM1_base")
    expected = (
        b"\x00\x01\x00\x00"  # CDR little endian
        + struct.pack("<iI", 1700000000, 250000000)  # header.stamp
        + struct.pack("<I", 10)
        + b"PSM1_base\x00"  # header.frame_id, with its NUL
        + b"\x00\x00"  # pad to 8 (relative to the end of the encapsulation header)
        + struct.pack("<7d", 0.01, -0.02, -0.15, 0.0, 0.0, 0.0, 1.0)
    )
    data = codec.encode_pose_stamped(msg)
    assert data[:4] == b"\x00\x01\x00\x00"
    assert len(data) == 84
    assert data == expected
    back = codec.decode_pose_stamped(data)
    assert back.frame_id == "PSM1_base"
    assert back.stamp == pytest.approx(1700000000.25)
    np.testing.assert_array_equal(back.position, [0.01, -0.02, -0.15])


def test_round_trips():
    js = codec.JointState(("yaw", "pitch"), [0.1, -0.2], [1.0, 2.0], [], 5.5, "")
    back = codec.decode_joint_state(codec.encode_joint_state(js))
    assert back.name == ("yaw", "pitch")
    np.testing.assert_array_equal(back.position, [0.1, -0.2])
    np.testing.assert_array_equal(back.velocity, [1.0, 2.0])
    assert back.effort.shape == (0,)

    st_msg = codec.OperatingState("ENABLED", True, False, 3.0, "")
    assert codec.decode_operating_state(codec.encode_operating_state(st_msg)) == st_msg

    cmd = codec.StringStamped("home", 4.0, "")
    assert codec.decode_string_stamped(codec.encode_string_stamped(cmd)) == cmd

    assert codec.decode_string(codec.encode_string('{"state": "idle"}')) == '{"state": "idle"}'

    dets = codec.DetectionArray(
        (
            codec.Detection("cat", [0.01, 0.02, -0.15], [0.01, 0.01, 0.01], id="cat_0"),
            codec.Detection("chair", [0.05, 0.0, -0.15], [0.02, 0.02, 0.04], score=0.5),
        ),
        7.0,
        "PSM1_base",
    )
    back = codec.decode_detections(codec.encode_detections(dets))
    assert [d.class_id for d in back.detections] == ["cat", "chair"]
    np.testing.assert_array_equal(back.detections[1].size, [0.02, 0.02, 0.04])
    np.testing.assert_array_equal(back.detections[0].position, [0.01, 0.02, -0.15])
    assert back.detections[0].id == "cat_0"
    assert back.frame_id == "PSM1_base"


def test_detection_layout_is_vision_msgs_4():
    """class_id sits in results[0].hypothesis, the box in bbox (vision_msgs 4.x, Humble)."""
    ros = codec.typestore().deserialize_cdr(
        codec.encode_detections(
            codec.DetectionArray((codec.Detection("cat", [1, 2, 3], [4, 5, 6]),))
        ),
        codec.DETECTION3D_ARRAY,
    )
    det = ros.detections[0]
    assert det.results[0].hypothesis.class_id == "cat"
    assert (det.bbox.center.position.x, det.bbox.size.z) == (1.0, 6.0)


def test_stamp_helpers():
    assert codec.seconds_to_stamp(1.5) == (1, 500000000)
    assert codec.seconds_to_stamp(-0.25) == (-1, 750000000)
    assert codec.seconds_to_stamp(2.9999999999) == (3, 0)
    assert codec.stamp_to_seconds(3, 250000000) == 3.25


def test_bad_payloads_raise_decode_error():
    good = codec.encode_pose_stamped(codec.PoseStamped([1, 2, 3], stamp=1.0, frame_id="PSM1_base"))
    for bad in (b"", b"\x00\x01", good[:40], b"\x01\x01\x00\x00" + good[4:], bytearray(good[:-8])):
        with pytest.raises(DecodeError):
            codec.decode_pose_stamped(bad)
    nan = bytearray(good)
    nan[28:36] = struct.pack("<d", float("nan"))
    with pytest.raises(DecodeError, match="NaN"):
        codec.decode_pose_stamped(bytes(nan))
    with pytest.raises(DecodeError):
        codec.decode_pose_stamped("not bytes")  # type: ignore[arg-type]
    # trailing padding is accepted, as DDS readers do
    assert codec.decode_pose_stamped(good + b"\x00\x00\x00").frame_id == "PSM1_base"



def rosbags_pose_bytes(m: codec.PoseStamped) -> bytes:
    """``m`` serialised by rosbags' own CDR writer (what the struct encoder replaced)."""
    store = codec.typestore()
    ros = store.types[codec.POSE_STAMPED](header=codec._header(m.stamp, m.frame_id),
                                          pose=codec._pose(m.position, m.orientation))
    return bytes(store.serialize_cdr(ros, codec.POSE_STAMPED, little_endian=True))


@given(position=st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=3, max_size=3),
       orientation=st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=4, max_size=4),
       stamp=st.floats(-1e10, 1e10), frame=st.text(max_size=40))
def test_the_pose_encoder_writes_what_rosbags_writes(position, orientation, stamp, frame):
    m = codec.PoseStamped(position, orientation, stamp, frame)
    data = codec.encode_pose_stamped(m)
    assert data == rosbags_pose_bytes(m)
    if np.all(np.isfinite(position)) and np.all(np.isfinite(orientation)):
        back = codec.decode_pose_stamped(data)
        assert back.frame_id == frame and np.array_equal(back.position, m.position)


def same_pose(a: codec.PoseStamped, b: codec.PoseStamped) -> bool:
    return (a.frame_id == b.frame_id and a.stamp == b.stamp and np.array_equal(a.position, b.position)
            and np.array_equal(a.orientation, b.orientation))


@pytest.mark.parametrize("frame", ["", "a", "ab", "abc", "abcd", "abcde", "abcdef", "abcdefg", "PSM1_base", "é_base"])
def test_the_fast_pose_reader_reads_every_padding(frame):
    m = codec.PoseStamped([0.1, -0.2, 0.3], [0.0, 0.0, 0.6, 0.8], 1.7e9 + 0.25, frame)
    raw = codec.encode_pose_stamped(m)
    fast = codec._pose_stamped_fast(raw)
    assert fast is not None and same_pose(fast, m) and same_pose(fast, codec._pose_stamped_general(raw))
    bad = bytearray(raw)
    bad[8:12] = struct.pack("<I", 1_000_000_000)  # nanosec
    assert codec._pose_stamped_fast(bytes(bad)) is None
    with pytest.raises(DecodeError, match="nanosec"):
        codec.decode_pose_stamped(bytes(bad))
    bad = bytearray(raw)
    bad[-8:] = struct.pack("<d", float("inf"))
    assert codec._pose_stamped_fast(bytes(bad)) is None
    with pytest.raises(DecodeError, match="orientation holds NaN or infinity"):
        codec.decode_pose_stamped(bytes(bad))


@given(frame=st.text(max_size=12), data=st.data())
def test_the_fast_pose_reader_answers_as_rosbags_does(frame, data):
    """Mutated messages: whatever the struct reader accepts, rosbags reads the same; what it passes on, the
    general path decides (a pose or a DecodeError)."""
    raw = bytearray(codec.encode_pose_stamped(codec.PoseStamped([0.1, -0.2, 0.3], [0, 0, 0.6, 0.8], 1.7e9 + 0.25,
                                                                frame)))
    raw = raw[:data.draw(st.integers(0, len(raw)))]
    for _ in range(data.draw(st.integers(0, 4))):
        if raw:
            raw[data.draw(st.integers(0, len(raw) - 1))] = data.draw(st.integers(0, 255))
    raw = bytes(raw + data.draw(st.binary(max_size=16)))
    fast = codec._pose_stamped_fast(raw)
    try:
        general = codec._pose_stamped_general(raw)
    except DecodeError:
        assert fast is None, fast
        return
    assert fast is None or same_pose(fast, general), (fast, general)
    assert same_pose(codec.decode_pose_stamped(raw), general)


VALID = [
    codec.encode_pose_stamped(codec.PoseStamped([1, 2, 3], stamp=1.0, frame_id="PSM1_base")),
    codec.encode_joint_state(codec.JointState(("a", "b"), [1, 2], [3, 4], [5, 6], 2.0, "x")),
    codec.encode_operating_state(codec.OperatingState("ENABLED", True, True, 3.0)),
    codec.encode_string_stamped(codec.StringStamped("enable", 4.0)),
    codec.encode_detections(
        codec.DetectionArray((codec.Detection("cat", [1, 2, 3], [1, 1, 1]),), 5.0)
    ),
    codec.encode_string("hello"),
    codec.encode_path(codec.TimedPath([[1, 2, 3], [4, 5, 6]], [6.0, 6.02], stamp=6.0, frame_id="PSM1_base")),
]


def _only_decode_error(decode, data):
    try:
        decode(data)
    except DecodeError:
        pass


@pytest.mark.parametrize("decode", DECODERS, ids=lambda f: f.__name__)
@given(data=st.binary(max_size=300))
def test_fuzz_random_bytes(decode, data):
    _only_decode_error(decode, data)


@pytest.mark.parametrize("decode", DECODERS, ids=lambda f: f.__name__)
@given(tail=st.binary(max_size=300))
def test_fuzz_valid_header_random_body(decode, tail):
    _only_decode_error(decode, b"\x00\x01\x00\x00" + tail)


@pytest.mark.parametrize("index", range(len(VALID)), ids=[f.__name__ for f in DECODERS])
@given(data=st.data())
def test_fuzz_mutated_valid_messages(index, data):
    """Truncate, flip bytes of, or extend a valid message; decode it with every decoder."""
    raw = bytearray(VALID[index])
    cut = data.draw(st.integers(0, len(raw)))
    raw = raw[:cut]
    for _ in range(data.draw(st.integers(0, 4))):
        if raw:
            i = data.draw(st.integers(0, len(raw) - 1))
            raw[i] = data.draw(st.integers(0, 255))
    raw += data.draw(st.binary(max_size=16))
    for decode in DECODERS:
        _only_decode_error(decode, bytes(raw))


def test_keys():
    assert keys.key("PSM1", keys.MEASURED_CP) == "PSM1/measured_cp"
    assert keys.key(None, keys.SCENE_OBSTACLES) == "scene/obstacles"
    assert keys.key(None, keys.CONTROLLER_GOAL) == "controller/goal"
    assert keys.key(None, keys.CONTROLLER_STATUS) == "controller/status"
    assert keys.key("PSM2", keys.SERVO_CP, namespace="/lab") == "lab/PSM2/servo_cp"
    for arm, topic in (
        ("PSM1", "/measured_cp"),
        ("PS*", "servo_cp"),
        ("", "servo_cp"),
        ("PSM1", "a//b"),
    ):
        with pytest.raises(InputError):
            keys.key(arm, topic)
    with pytest.raises(InputError, match="style"):
        keys.key("PSM1", "servo_cp", style="rmw_zenoh")
