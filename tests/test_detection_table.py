"""The compiled Detection3DArray reader against the rosbags codec: same answers, bounded work, DecodeError only."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from wary.controller.wire import codec
from wary.controller.wire.detections import DetectionTable, decode_detection_table, peek_header
from wary.controller.wire.errors import DecodeError

from tests.support.fuzzing import fuzz_settings, mutated_bytes

finite = st.floats(-1e3, 1e3, allow_nan=False)
score = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from((0.5, 0.5, -2.0, float("nan")))
text = st.text(max_size=10)


def _unit(q: list[float]) -> list[float]:
    n = float(np.linalg.norm(q))
    return [0.0, 0.0, 0.0, 1.0] if n < 1e-6 else [c / n for c in q]


# orientations: unit quaternions (the readers refuse others: tests/test_oriented_detections.py)
unit_quaternion = st.lists(finite, min_size=4, max_size=4).map(_unit)


def ros_message(dets, stamp: float, frame_id: str, little_endian: bool = True) -> bytes:
    """A Detection3DArray through rosbags, with any number of hypotheses per detection.

    ``dets``: (results [(class_id, score)], centre (3,), orientation (4,), size (3,), id).
    """
    c = codec._cls
    header = codec._header(stamp, frame_id)
    out = []
    for results, centre, quat, size, ident in dets:
        pose = codec._pose(np.array(centre, float), np.array(quat, float))
        hyps = [c("vision_msgs/msg/ObjectHypothesisWithPose")(
            hypothesis=c("vision_msgs/msg/ObjectHypothesis")(class_id=k, score=s),
            pose=c("geometry_msgs/msg/PoseWithCovariance")(pose=pose, covariance=np.arange(36.0)))
            for k, s in results]
        box = c("vision_msgs/msg/BoundingBox3D")(center=pose, size=c("geometry_msgs/msg/Vector3")(
            x=size[0], y=size[1], z=size[2]))
        out.append(c("vision_msgs/msg/Detection3D")(header=header, results=hyps, bbox=box, id=ident))
    msg = c(codec.DETECTION3D_ARRAY)(header=header, detections=out)
    return bytes(codec.typestore().serialize_cdr(msg, codec.DETECTION3D_ARRAY, little_endian=little_endian))


@st.composite
def messages(draw) -> bytes:
    dets = [(draw(st.lists(st.tuples(text, score), max_size=3)), draw(st.lists(finite, min_size=3, max_size=3)),
             draw(unit_quaternion), draw(st.lists(finite, min_size=3, max_size=3)), draw(text))
            for _ in range(draw(st.integers(0, 4)))]
    return ros_message(dets, draw(st.floats(0, 2e9)), draw(text), draw(st.booleans()))


def same(table: DetectionTable, ref: codec.DetectionArray, total: int | None = None) -> None:
    dets = ref.detections
    assert table.labels == tuple(d.class_id for d in dets)
    assert table.ids == tuple(d.id for d in dets)
    n = len(dets)
    for name, width in (("position", 3), ("size", 3), ("orientation", 4)):
        assert np.array_equal(getattr(table, name), np.array([getattr(d, name) for d in dets]).reshape(n, width))
    assert np.array_equal(table.score, np.array([d.score for d in dets]).reshape(n), equal_nan=True)
    assert (table.stamp, table.frame_id, table.total) == (ref.stamp, ref.frame_id, n if total is None else total)


@fuzz_settings(150)
@given(messages())
def test_the_table_reads_what_the_codec_reads(payload):
    same(decode_detection_table(payload), codec.decode_detections(payload))
    assert peek_header(payload) == (codec.decode_detections(payload).stamp, codec.decode_detections(payload).frame_id)


@fuzz_settings(300)
@given(st.data())
def test_mutated_messages_fail_exactly_where_the_codec_fails(data):
    payload = data.draw(mutated_bytes(data.draw(messages())))
    try:
        ref = codec.decode_detections(payload)
    except DecodeError:
        ref = None
    try:
        table = decode_detection_table(payload)
    except DecodeError:
        table = None
    if ref is None:
        assert table is None
    else:
        assert table is not None
        same(table, ref)
    try:
        peek_header(payload)
    except DecodeError:
        pass


@fuzz_settings(200)
@given(st.binary(max_size=200), st.booleans())
def test_random_bytes_raise_only_decode_error(data, with_header):
    payload = (codec.CDR_LE_HEADER if with_header else b"") + data
    for decode in (decode_detection_table, peek_header):
        try:
            decode(payload)
        except DecodeError:
            pass


def clutter(n: int, stamp: float = 1.7e9) -> bytes:
    return codec.encode_detections(codec.DetectionArray(tuple(
        codec.Detection("cat" if i % 2 else "gauze", [0.01 * i, 0.0, -0.15], [0.01, 0.01, 0.01], id=f"o{i}")
        for i in range(n)), stamp, "PSM1_base"))


def test_reading_stops_after_max_detections_and_reports_the_declared_count():
    payload = clutter(50)
    table = decode_detection_table(payload, max_detections=10)
    assert len(table) == 10 and table.total == 50 and table.truncated == 40
    same(table, codec.DetectionArray(codec.decode_detections(payload).detections[:10], table.stamp, "PSM1_base"), 50)
    # what lies beyond the first 10 is never read: a NaN in detection 30 does not stop the first 10
    nan = struct.pack("<d", float("nan"))
    x30 = struct.pack("<d", 0.01 * 30)  # detection 30's centre x (its hypothesis pose and its box)
    assert payload.count(x30) >= 1
    spoiled = payload.replace(x30, nan)
    with pytest.raises(DecodeError, match="NaN"):
        codec.decode_detections(spoiled)
    assert len(decode_detection_table(spoiled, 10)) == 10
    with pytest.raises(DecodeError, match=r"detections\[30\]"):
        decode_detection_table(spoiled)


def test_a_declared_count_that_cannot_fit_is_refused_at_once():
    payload = bytearray(clutter(2))
    at = 4 + 8 + 4 + len(b"PSM1_base\x00")
    at += (-(at - 4)) % 4
    assert struct.unpack_from("<I", payload, at)[0] == 2
    struct.pack_into("<I", payload, at, 0xFFFFFFFF)
    with pytest.raises(DecodeError, match="cannot fit"):  # from the count, before reading any entry
        decode_detection_table(bytes(payload), max_detections=10)
    with pytest.raises(DecodeError):
        codec.decode_detections(bytes(payload))


def test_a_table_of_detections_gives_them_back():
    dets = codec.decode_detections(clutter(3)).detections
    back = DetectionTable.of(dets).detections()
    assert [d.class_id for d in back] == [d.class_id for d in dets]
    assert all(np.array_equal(a.position, b.position) for a, b in zip(back, dets, strict=True))
    assert math.isclose(decode_detection_table(clutter(0)).stamp, 1.7e9)


def test_invalid_utf8_in_a_string_the_controller_does_not_use_is_refused_as_by_the_codec():
    payload = ros_message([([("gauze", 0.1), ("xx", 0.9)], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0],
                            [0.0, 0.0, 0.0], "o")], 1.7e9, "PSM1_base")
    at = payload.index(b"gauze")
    spoiled = payload[:at] + b"g\xc2\x00ze" + payload[at + 5:]  # the losing hypothesis's class_id
    with pytest.raises(DecodeError):
        codec.decode_detections(spoiled)
    with pytest.raises(DecodeError, match="UTF-8"):
        decode_detection_table(spoiled)
    assert decode_detection_table(payload).labels == ("xx",)
