"""rosbag2 recordings (sqlite3 or MCAP) -> demonstrations: the reader and the cutting, for ``wary import``.

A dVRK user records a teaching session with ``ros2 bag record /PSM1/measured_cp /scene/obstacles``.
:func:`read_bag` reads such a bag with ``rosbags`` (a bag directory with its ``metadata.yaml``, or
one ``.db3`` or ``.mcap`` file) and decodes the two topics with the wire codec
(:mod:`wary.controller.wire.codec`: the bag holds the same CDR bytes a DDS reader receives):

* the pose topic (``geometry_msgs/msg/PoseStamped``): times are the header stamps (the arm's
  clock, as ``wary record`` uses them); a message stamped zero takes the time the bag recorded
  it; a sample not after the previous one is skipped and counted;
* the obstacles topic (``vision_msgs/msg/Detection3DArray``), optional: each message with the
  time the bag recorded it, the one clock the two topics share.

Every ``frame_id`` must be the expected frame (``PSM1_base``) or empty; another frame is an error
naming the topic and the frame found. A bag that is missing, unreadable or corrupt, lacks a topic,
holds it with another type, holds no pose, or holds a message that does not decode, is an
:class:`~wary.controller.base.errors.InputError` naming the bag and the topic.

:func:`demonstrations_of` cuts the recording into motions (:mod:`.motions`) and gives each kept
motion its obstacles: the detections in effect during it (the last message before it starts and
every message during it), merged by class and centre (:func:`merge_detections`), or the obstacles
given for every demonstration (``--scene``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from wary.controller.base.errors import InputError
from wary.controller.formats.motion_options import MotionOptions
from wary.controller.formats.motions import KEPT, Motion, find_motions
from wary.controller.formats.recording import thin, trim_still
from wary.controller.formats.scene import ObstacleSpec
from wary.controller.wire import codec
from wary.controller.wire.errors import DecodeError

POSE_TYPE = codec.POSE_STAMPED
DETECTIONS_TYPE = codec.DETECTION3D_ARRAY
MERGE_RADIUS = 0.01  # m: detections of one class this close are one object


@dataclass(frozen=True)
class BagRecording:
    """What :func:`read_bag` read from one bag.

    Parameters
    ----------
    path: the bag. pose_topic, obstacles_topic: the topics read (``obstacles_topic`` None: none).
    t: (n,) pose times, s (header stamps). x: (n, 3) tool positions, m, in ``frame``.
    log_t: (n,) when the bag recorded each pose, s.
    detections: (recorded time s, message) per obstacles message, in recorded order.
    frame: the expected frame. skipped: poses not after the previous one.
    """

    path: Path
    pose_topic: str
    obstacles_topic: str | None
    t: np.ndarray
    x: np.ndarray
    log_t: np.ndarray
    detections: tuple[tuple[float, codec.DetectionArray], ...]
    frame: str
    skipped: int = 0

    @property
    def name(self) -> str:
        """The bag's name: a bag directory's name, or a storage file's stem."""
        return self.path.name if self.path.is_dir() else self.path.stem


@dataclass(frozen=True)
class BagDemonstration:
    """One demonstration cut from a bag: ``t`` (m,) s from 0, ``x`` (m, 3) m, its obstacles and its motion."""

    name: str
    t: np.ndarray
    x: np.ndarray
    obstacles: tuple[ObstacleSpec, ...]
    motion: Motion
    start: float  # s since the bag's first pose


def _fail(message: str, path: Path, topic: str | None = None) -> InputError:
    return InputError(message, file=path, field=topic)


def _topic_types(reader) -> dict[str, set[str]]:
    out: dict[str, set[str]] = {}
    for c in reader.connections:
        out.setdefault(c.topic, set()).add(c.msgtype)
    return out


def _check_topic(types: dict[str, set[str]], topic: str, msgtype: str, path: Path) -> None:
    if topic not in types:
        known = ", ".join(sorted(types)) or "none"
        raise _fail(f"no such topic in this bag (topics: {known})", path, topic)
    found = types[topic]
    if found != {msgtype}:
        raise _fail(f"has type {', '.join(sorted(found))}, expected {msgtype}", path, topic)


def _check_frame(frame_id: str, frame: str, path: Path, topic: str, index: int) -> None:
    if frame_id not in ("", frame):
        raise _fail(f"message {index} is in frame {frame_id!r}, expected {frame!r} (--frame)", path, topic)


def _open(path: Path):
    from rosbags.rosbag2 import Reader

    if not path.exists():
        raise _fail("bag not found", path)
    try:
        reader = Reader(path)
        reader.open()
    except Exception as exc:  # rosbags, sqlite3, mcap and yaml each raise their own errors
        raise _fail(f"cannot read the bag ({type(exc).__name__}: {exc})", path) from None
    return reader


def read_bag(path: str | Path, pose_topic: str, obstacles_topic: str | None = None, *,
             frame: str = "PSM1_base", obstacles_required: bool = True) -> BagRecording:
    """Read the tool's poses and, optionally, the obstacles from one rosbag2 bag (see the module docstring).

    Parameters
    ----------
    path: a bag directory, or one ``.db3`` / ``.mcap`` file.
    pose_topic: e.g. ``/PSM1/measured_cp``. obstacles_topic: e.g. ``/scene/obstacles``, or None.
    frame: the ``frame_id`` every message must have (or leave empty).
    obstacles_required: a missing obstacles topic is an error; else the bag has no obstacles.
    """
    path = Path(path)
    reader = _open(path)
    topic = None
    try:
        types = _topic_types(reader)
        _check_topic(types, pose_topic, POSE_TYPE, path)
        if obstacles_topic is not None and obstacles_topic not in types and not obstacles_required:
            obstacles_topic = None
        if obstacles_topic is not None:
            _check_topic(types, obstacles_topic, DETECTIONS_TYPE, path)
        wanted = [c for c in reader.connections if c.topic in (pose_topic, obstacles_topic)]
        times, log_times, points, detections = [], [], [], []
        counts = {pose_topic: 0, obstacles_topic: 0}
        skipped = 0
        for connection, timestamp, raw in reader.messages(connections=wanted):
            topic = connection.topic
            index = counts[topic]
            counts[topic] += 1
            logged = timestamp * 1e-9
            try:
                msg = (codec.decode_pose_stamped if topic == pose_topic else codec.decode_detections)(raw)
            except DecodeError as exc:
                raise _fail(f"message {index} does not decode ({exc})", path, topic) from None
            _check_frame(msg.frame_id, frame, path, topic, index)
            if topic != pose_topic:
                detections.append((logged, msg))
                continue
            stamp = msg.stamp if msg.stamp != 0.0 else logged
            if times and stamp <= times[-1]:
                skipped += 1
                continue
            times.append(stamp)
            log_times.append(logged)
            points.append(msg.position)
    except InputError:
        raise
    except Exception as exc:  # a storage file that breaks part-way
        raise _fail(f"cannot read the bag ({type(exc).__name__}: {exc})", path, topic) from None
    finally:
        try:
            reader.close()
        except Exception:
            pass
    if len(times) < 2:
        raise _fail(f"expected at least 2 poses, found {len(times)}", path, pose_topic)
    return BagRecording(path, pose_topic, obstacles_topic, np.array(times), np.array(points, float).reshape(-1, 3),
                        np.array(log_times), tuple(detections), frame, skipped)


def merge_detections(messages: Sequence[codec.DetectionArray],
                     radius: float = MERGE_RADIUS) -> tuple[ObstacleSpec, ...]:
    """The objects of several detection messages: one per class and centre (within ``radius`` m).

    Each object's position is the mean of the detections merged into it, its size (when the
    detections had one) their mean size. A detection without a class is ``unknown``. Objects are
    ordered by first appearance.
    """
    groups: list[tuple[str, list[np.ndarray], list[np.ndarray]]] = []
    for msg in messages:
        for d in msg.detections:
            name = d.class_id or "unknown"
            pos = np.asarray(d.position, float)
            for cls, ps, sizes in groups:
                if cls == name and float(np.linalg.norm(np.mean(ps, axis=0) - pos)) <= radius:
                    ps.append(pos)
                    if np.any(np.asarray(d.size) > 0):
                        sizes.append(np.asarray(d.size, float))
                    break
            else:
                groups.append((name, [pos], [np.asarray(d.size, float)] if np.any(np.asarray(d.size) > 0) else []))
    out = []
    for cls, ps, sizes in groups:
        size = tuple(float(v) for v in np.mean(sizes, axis=0)) if sizes else None
        out.append(ObstacleSpec(**{"class": cls, "position": tuple(float(v) for v in np.mean(ps, axis=0)),
                                   "size": size}))
    return tuple(out)


def detections_during(rec: BagRecording, first: int, last: int) -> list[codec.DetectionArray]:
    """The obstacles messages in effect while poses ``first``..``last`` were recorded: the last one before
    and every one during (by the bag's recording times)."""
    t0, t1 = rec.log_t[first], rec.log_t[last]
    before = [m for t, m in rec.detections if t <= t0]
    during = [m for t, m in rec.detections if t0 < t <= t1]
    return before[-1:] + during


def demonstrations_of(rec: BagRecording, options: MotionOptions | None = None, *, rate: float | None = 100.0,
                      obstacles: Sequence[ObstacleSpec] | None = None) -> tuple[list[BagDemonstration], list[Motion]]:
    """Cut one bag into demonstrations; returns (the kept ones, every motion with its verdict).

    Parameters
    ----------
    rec: a bag read by :func:`read_bag`.
    options: the segmentation (:class:`~.motion_options.MotionOptions`).
    rate: thin each demonstration to at most this many samples per second (Hz), None for all.
    obstacles: the same obstacles for every demonstration (3-D, ``rec.frame``), instead of the bag's.
    """
    motions = find_motions(rec.t, rec.x, options)
    out = []
    for motion in motions:
        if motion.verdict != KEPT:
            continue
        t = rec.t[motion.first:motion.last + 1]
        x = rec.x[motion.first:motion.last + 1]
        t, x = trim_still(t, x)
        if len(t) < 2:
            continue
        t, x = thin(t, x, rate)
        if obstacles is not None:
            obs = tuple(obstacles)
        elif rec.obstacles_topic is not None:
            obs = merge_detections(detections_during(rec, motion.first, motion.last))
        else:
            obs = ()
        name = f"{rec.name}_{len(out) + 1:02d}"
        out.append(BagDemonstration(name, t - t[0], x, obs, motion, motion.start - float(rec.t[0])))
    return out, motions
