"""Writing real rosbag2 bags (sqlite3 or MCAP) with ``rosbags``' writer, as ``ros2 bag record`` would.

Messages are the wire codec's CDR bytes (what a DDS reader receives and ``ros2 bag record`` stores),
written with the time the "recorder" received them; connections carry the message definitions of
the wire's type store, so that the bags are self-describing like ROS 2's.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from wary.controller.wire import codec

STORAGES = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}


def write_bag(path: Path, storage: str, messages: dict[str, tuple[str, Iterable[tuple[float, bytes]]]]) -> Path:
    """Write a bag at ``path`` (a new directory): ``messages`` maps topic -> (ROS type, [(recorded s, CDR bytes)])."""
    store = codec.typestore()
    writer = Writer(path, version=9, storage_plugin=STORAGES[storage])
    writer.open()
    try:
        rows = []
        for topic, (msgtype, items) in messages.items():
            connection = writer.add_connection(topic, msgtype, typestore=store)
            rows += [(float(t), i, connection, data) for i, (t, data) in enumerate(items)]
        for t, _, connection, data in sorted(rows, key=lambda r: (r[0], r[1])):
            writer.write(connection, round(t * 1e9), data)
    finally:
        writer.close()
    return path


def pose_messages(t: np.ndarray, x: np.ndarray, frame: str = "PSM1_base", latency: float = 0.001):
    """(recorded s, CDR) of ``measured_cp`` samples at times ``t`` (n,) s and positions ``x`` (n, 3) m."""
    return [(float(ti) + latency, codec.encode_pose_stamped(codec.PoseStamped(p, stamp=float(ti), frame_id=frame)))
            for ti, p in zip(t, x, strict=True)]


def detection_messages(times: Iterable[float], objects: list[tuple[str, np.ndarray]] | None = None, *,
                       schedule=None, frame: str = "PSM1_base"):
    """(recorded s, CDR) of ``scene/obstacles`` at ``times``: ``objects`` [(class, position (3,))] at every time,
    or ``schedule(t)`` -> such a list."""
    out = []
    for t in times:
        objs = schedule(t) if schedule is not None else objects
        dets = tuple(codec.Detection(c, np.asarray(p, float), id=f"{c}_{i}") for i, (c, p) in enumerate(objs))
        out.append((float(t), codec.encode_detections(codec.DetectionArray(dets, float(t), frame))))
    return out
