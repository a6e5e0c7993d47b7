"""A stroke's controller sees, of the crumbs, only the one the stroke is for (``sweep/obstacles``)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from wary.controller.tasks.sweep.scene import CRUMB
from wary.controller.tasks.sweep.wire import focused
from wary.controller.wire import codec


def scene() -> codec.DetectionArray:
    dets = [codec.Detection(cls, np.array([0.01 * i, 0.02, -0.15]), np.array([0.02, 0.02, 0.02]), id=f"{cls}_{i}")
            for i, cls in enumerate((CRUMB, CRUMB, "vase", CRUMB, "pan"))]
    return codec.DetectionArray(tuple(dets), stamp=1766650000.25, frame_id="PSM1_base")


def test_the_other_crumbs_are_left_out_and_every_other_object_passes():
    msg = scene()
    assert [d.id for d in focused(msg.detections, CRUMB, "crumb_1")] == ["crumb_1", "vase_2", "pan_4"]
    assert [d.id for d in focused(msg.detections, CRUMB, None)] == [d.id for d in msg.detections]
    # a crumb already gone (in the pan, out of view): the vase and the pan still pass
    assert [d.id for d in focused(msg.detections, CRUMB, "crumb_9")] == ["vase_2", "pan_4"]


def test_the_relayed_message_keeps_the_cameras_stamp_frame_and_boxes():
    msg = scene()
    out = codec.decode_detections(codec.encode_detections(replace(msg, detections=focused(msg.detections, CRUMB,
                                                                                           "crumb_3"))))
    assert out.stamp == msg.stamp and out.frame_id == msg.frame_id
    kept = {d.id: d for d in msg.detections}
    assert [d.id for d in out.detections] == ["vase_2", "crumb_3", "pan_4"]
    for d in out.detections:
        assert d.class_id == kept[d.id].class_id
        np.testing.assert_allclose(d.position, kept[d.id].position)
        np.testing.assert_allclose(d.size, kept[d.id].size)
