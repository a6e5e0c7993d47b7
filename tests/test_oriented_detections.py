"""A detection's ``bbox.center.orientation``: decoded and checked (non-unit or NaN: a dropped, counted
message). Its use, the class geometry in the object's own axes: tests/test_oriented_collision.py."""

from __future__ import annotations

import numpy as np
import pytest
from wary.controller.service.inbox import Inbox
from wary.controller.wire import codec
from wary.controller.wire.detections import decode_detection_table
from wary.controller.wire.errors import DecodeError

FRAME = "PSM1_base"


class _Sample:
    def __init__(self, payload: bytes):
        self.payload = self
        self.to_bytes = lambda: payload


def payload(quaternions, stamp: float = 1.7e9) -> bytes:
    dets = tuple(codec.Detection("plank", [0.01 * i, 0.0, -0.1], [0.01, 0.1, 0.04], orientation=q, id=f"p{i}")
                 for i, q in enumerate(quaternions))
    return codec.encode_detections(codec.DetectionArray(dets, stamp, FRAME))


def test_fuzzed_quaternions_decode_exactly_when_unit_and_finite():
    rng = np.random.default_rng(11)
    for i in range(120):
        q = rng.normal(size=4)
        kind = i % 5
        if kind == 0:
            q /= np.linalg.norm(q)
        elif kind == 1:
            q *= rng.uniform(1.002, 5.0) / np.linalg.norm(q)
        elif kind == 2:
            q *= rng.uniform(0.0, 0.998) / np.linalg.norm(q)
        elif kind == 3:
            q[rng.integers(4)] = rng.choice([np.nan, np.inf, -np.inf])
        else:
            q = np.zeros(4)  # "unknown" from a sloppy publisher: the box's axes would be a guess
        good = [0.0, 0.0, 0.0, 1.0]
        data = payload([good, q, good])
        if kind == 0:
            table = decode_detection_table(data)
            assert np.array_equal(table.orientation[1], q)
            assert np.array_equal(codec.decode_detections(data).detections[1].orientation, q)
        else:
            for reader in (decode_detection_table, codec.decode_detections):
                with pytest.raises(DecodeError, match=r"detections\[1\]\.bbox\.center\.orientation"):
                    reader(data)


def test_a_message_with_a_bad_quaternion_is_dropped_and_counted_and_the_next_one_is_taken():
    inbox = Inbox(FRAME)
    inbox.on_obstacles(_Sample(payload([[0.0, 0.0, 0.0, 1.0]], 1.7e9)))
    assert inbox.snapshot().perception_ok
    inbox.on_obstacles(_Sample(payload([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.5, 0.5]], 1.7e9 + 0.1)))
    assert inbox.dropped.snapshot()["obstacles"] == 1 and inbox.reasons["obstacles"]["malformed"] == 1
    snap = inbox.snapshot()
    assert not snap.perception_ok and "malformed" in snap.perception_problem
    inbox.on_obstacles(_Sample(payload([[0.0, 0.0, np.sin(0.3), np.cos(0.3)]], 1.7e9 + 0.2)))
    snap = inbox.snapshot()
    turned = [0.0, 0.0, np.sin(0.3), np.cos(0.3)]
    assert snap.perception_ok and np.allclose(snap.obstacles.as_table().orientation[0], turned)
