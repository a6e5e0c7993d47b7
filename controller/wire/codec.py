"""ROS 2 messages <-> CDR bytes, as zenoh-bridge-ros2dds carries them (pure: no I/O).

A payload is the CDR serialisation of the ROS 2 message, including its 4-byte encapsulation
header (``00 01 00 00``: CDR, little endian). Messages in and out are small frozen dataclasses
holding numpy arrays; units are SI (m, rad, s) and orientations are quaternions ``(x, y, z, w)``.

Serialisation uses the ``rosbags`` type system (ROS 2 Humble definitions), with the
``crtk_msgs`` and ``vision_msgs`` types registered from the ``.msg`` files in ``msg/``; only
``nav_msgs/msg/Path`` (the controller's plan, sent from its control loop) and
``geometry_msgs/msg/PoseStamped`` (500 Hz each way) are written directly with numpy and
:mod:`struct`, byte for byte as rosbags writes them, and a well-formed PoseStamped is read so.

Every ``decode_*`` raises :class:`~wary.controller.wire.errors.DecodeError` on malformed bytes
and nothing else. Trailing bytes after a complete message are ignored, as DDS readers do
(CDR payloads may be padded to a multiple of 4 bytes).
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from typing import Any

import numpy as np
from wary.controller.wire.errors import DecodeError

#: Encapsulation header of a little-endian CDR payload.
CDR_LE_HEADER = b"\x00\x01\x00\x00"

POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
JOINT_STATE = "sensor_msgs/msg/JointState"
OPERATING_STATE = "crtk_msgs/msg/OperatingState"
STRING_STAMPED = "crtk_msgs/msg/StringStamped"
DETECTION3D_ARRAY = "vision_msgs/msg/Detection3DArray"
STRING = "std_msgs/msg/String"
NAV_PATH = "nav_msgs/msg/Path"

#: The ``.msg`` files shipped in ``msg/<package>/<Type>.msg``, registered in this order.
EXTRA_TYPES: tuple[str, ...] = (
    "crtk_msgs/msg/OperatingState",
    "crtk_msgs/msg/StringStamped",
    "vision_msgs/msg/ObjectHypothesis",
    "vision_msgs/msg/ObjectHypothesisWithPose",
    "vision_msgs/msg/BoundingBox3D",
    "vision_msgs/msg/Detection3D",
    "vision_msgs/msg/Detection3DArray",
)

_IDENTITY_Q = (0.0, 0.0, 0.0, 1.0)
_INT32_MAX = 2**31 - 1


# --------------------------------------------------------------------------------------------
# message dataclasses
# --------------------------------------------------------------------------------------------


def _vec(values: Any, n: int, name: str) -> np.ndarray:
    arr = np.array(values, dtype=float).reshape(-1)
    if arr.shape != (n,):
        raise ValueError(f"{name}: expected {n} values, got {arr.shape[0]}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, slots=True)
class PoseStamped:
    """A pose in a frame: ``position`` (3,) m, ``orientation`` (4,) quaternion xyzw.

    ``stamp`` is the sender's clock in seconds (0.0 means invalid data); ``frame_id`` names
    the frame the pose is expressed in (``PSM1_base`` for the arm).
    """

    position: np.ndarray
    orientation: np.ndarray = field(default_factory=lambda: np.array(_IDENTITY_Q))
    stamp: float = 0.0
    frame_id: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _vec(self.position, 3, "position"))
        object.__setattr__(self, "orientation", _vec(self.orientation, 4, "orientation"))


@dataclass(frozen=True, slots=True)
class JointState:
    """Joint positions (n,) in rad or m, named; ``velocity`` and ``effort`` may be empty (0,)."""

    name: tuple[str, ...]
    position: np.ndarray
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(0))
    effort: np.ndarray = field(default_factory=lambda: np.zeros(0))
    stamp: float = 0.0
    frame_id: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", tuple(str(n) for n in self.name))
        for attr in ("position", "velocity", "effort"):
            arr = np.array(getattr(self, attr), dtype=float).reshape(-1)
            arr.setflags(write=False)
            object.__setattr__(self, attr, arr)


@dataclass(frozen=True, slots=True)
class OperatingState:
    """CRTK operating state: ``state`` is DISABLED, ENABLED, PAUSED or FAULT."""

    state: str
    is_homed: bool = False
    is_busy: bool = False
    stamp: float = 0.0
    frame_id: str = ""


@dataclass(frozen=True, slots=True)
class StringStamped:
    """A stamped string (``crtk_msgs/StringStamped``), e.g. a ``state_command``."""

    string: str
    stamp: float = 0.0
    frame_id: str = ""


@dataclass(frozen=True, slots=True)
class Detection:
    """One detected object: class name, box centre ``position`` (3,) m, box ``size`` (3,) m.

    ``orientation`` (4,) xyzw is the box orientation; ``score`` in [0, 1]; ``id`` a tracking id.
    """

    class_id: str
    position: np.ndarray
    size: np.ndarray = field(default_factory=lambda: np.zeros(3))
    orientation: np.ndarray = field(default_factory=lambda: np.array(_IDENTITY_Q))
    score: float = 1.0
    id: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _vec(self.position, 3, "position"))
        object.__setattr__(self, "size", _vec(self.size, 3, "size"))
        object.__setattr__(self, "orientation", _vec(self.orientation, 4, "orientation"))


@dataclass(frozen=True, slots=True)
class DetectionArray:
    """All detections at one time (``vision_msgs/Detection3DArray``)."""

    detections: tuple[Detection, ...] = ()
    stamp: float = 0.0
    frame_id: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "detections", tuple(self.detections))


@dataclass(frozen=True, slots=True)
class TimedPath:
    """A path of timed poses in one frame (``nav_msgs/msg/Path``): the controller's plan or nominal.

    ``positions`` (n, 3) m; ``stamps`` (n,) s, the time of each pose (its header stamp);
    ``orientations`` (n, 4) quaternions xyzw (identity when not given); ``stamp`` the path's own
    header stamp, s; ``frame_id`` the frame of the path and of every pose.
    """

    positions: np.ndarray
    stamps: np.ndarray
    orientations: np.ndarray | None = None
    stamp: float = 0.0
    frame_id: str = ""

    def __post_init__(self) -> None:
        pos = np.array(self.positions, dtype=float).reshape(-1, 3)
        stamps = np.array(self.stamps, dtype=float).reshape(-1)
        if stamps.shape[0] != pos.shape[0]:
            raise ValueError(f"stamps: expected {pos.shape[0]} values, got {stamps.shape[0]}")
        if self.orientations is None:
            quat = np.tile(np.array(_IDENTITY_Q), (pos.shape[0], 1))
        else:
            quat = np.array(self.orientations, dtype=float).reshape(-1, 4)
            if quat.shape[0] != pos.shape[0]:
                raise ValueError(f"orientations: expected {pos.shape[0]} rows, got {quat.shape[0]}")
        for attr, arr in (("positions", pos), ("stamps", stamps), ("orientations", quat)):
            arr.setflags(write=False)
            object.__setattr__(self, attr, arr)


# --------------------------------------------------------------------------------------------
# type store
# --------------------------------------------------------------------------------------------


def _read_msg_text(typename: str) -> str:
    pkg, _, name = typename.split("/")
    return resources.files(__package__).joinpath("msg", pkg, f"{name}.msg").read_text("utf-8")


@cache
def typestore():
    """Return the rosbags type store: ROS 2 Humble plus ``crtk_msgs`` and ``vision_msgs``."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    types: dict = {}
    for typename in EXTRA_TYPES:
        types.update(get_types_from_msg(_read_msg_text(typename), typename))
    store.register(types)
    return store


@cache
def _cls(typename: str):
    return typestore().types[typename]


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------


def seconds_to_stamp(t: float) -> tuple[int, int]:
    """Split seconds into ROS ``(sec, nanosec)``; ``sec`` is clamped to int32, ``nanosec`` < 1e9."""
    if not math.isfinite(t):
        raise ValueError(f"stamp: expected a finite time, got {t}")
    sec = math.floor(t)
    nsec = round((t - sec) * 1e9)
    if nsec >= 1_000_000_000:
        sec, nsec = sec + 1, nsec - 1_000_000_000
    sec = max(-(2**31), min(_INT32_MAX, sec))
    return int(sec), int(nsec)


def seconds_to_stamps(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`seconds_to_stamp` of every time in ``t`` (n,) s: ``(sec, nanosec)`` as int64 arrays (n,)."""
    t = np.asarray(t, dtype=float).reshape(-1)
    if not np.all(np.isfinite(t)):
        raise ValueError("stamps: expected finite times")
    sec = np.floor(t)
    nsec = np.round((t - sec) * 1e9)
    carry = nsec >= 1e9
    sec = np.clip(sec + carry, -(2**31), _INT32_MAX).astype(np.int64)
    return sec, (nsec - 1e9 * carry).astype(np.int64)


def stamp_to_seconds(sec: int, nanosec: int) -> float:
    """Join ROS ``(sec, nanosec)`` into seconds."""
    return float(sec) + float(nanosec) * 1e-9


def _header(stamp: float, frame_id: str):
    sec, nsec = seconds_to_stamp(stamp)
    time = _cls("builtin_interfaces/msg/Time")(sec=sec, nanosec=nsec)
    return _cls("std_msgs/msg/Header")(stamp=time, frame_id=frame_id)


def _pose(position: np.ndarray, orientation: np.ndarray):
    p, q = position, orientation
    return _cls("geometry_msgs/msg/Pose")(
        position=_cls("geometry_msgs/msg/Point")(x=float(p[0]), y=float(p[1]), z=float(p[2])),
        orientation=_cls("geometry_msgs/msg/Quaternion")(
            x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])
        ),
    )


def _serialize(msg: Any, typename: str) -> bytes:
    return bytes(typestore().serialize_cdr(msg, typename, little_endian=True))


def _deserialize(data: bytes | bytearray | memoryview, typename: str) -> Any:
    if not isinstance(data, bytes | bytearray | memoryview):
        raise DecodeError(f"expected bytes, got {type(data).__name__}", typename=typename)
    raw = bytes(data)
    if len(raw) < 4:
        raise DecodeError(
            f"payload of {len(raw)} bytes is shorter than the CDR header", typename=typename
        )
    if raw[0] != 0 or raw[1] not in (0, 1):
        raise DecodeError(
            f"expected CDR encapsulation 00 01 (or 00 00), got {raw[:2].hex(' ')}",
            typename=typename,
        )
    try:
        return typestore().deserialize_cdr(raw, typename)
    except Exception as exc:  # rosbags raises struct.error, IndexError, UnicodeDecodeError, ...
        raise DecodeError(
            f"malformed CDR ({type(exc).__name__}: {exc})", typename=typename
        ) from None


def _stamp_of(header: Any, typename: str) -> float:
    nsec = header.stamp.nanosec
    if nsec >= 1_000_000_000:
        raise DecodeError(f"header.stamp.nanosec {nsec} is not below 1e9", typename=typename)
    return stamp_to_seconds(header.stamp.sec, nsec)


def _finite(values: list[float], what: str, typename: str) -> np.ndarray:
    arr = np.array(values, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise DecodeError(f"{what} holds NaN or infinity", typename=typename)
    arr.setflags(write=False)
    return arr


def _point(p: Any) -> list[float]:
    return [p.x, p.y, p.z]


def _quat(q: Any) -> list[float]:
    return [q.x, q.y, q.z, q.w]


# --------------------------------------------------------------------------------------------
# geometry_msgs/msg/PoseStamped
# --------------------------------------------------------------------------------------------


def _pose_doubles_at(frame_bytes: int) -> int:
    """Where the 7 doubles of a PoseStamped start in its payload when its ``frame_id`` has ``frame_bytes`` bytes
    (its NUL included): after the encapsulation header, the stamp, the string's length and the string, on the
    8-byte grid counted from the end of the encapsulation header."""
    return 16 + frame_bytes + (-(12 + frame_bytes) % 8)


@cache
def _pose_stamped_layout(frame_bytes: int) -> struct.Struct:
    """The CDR layout of a PoseStamped whose ``frame_id`` has ``frame_bytes`` bytes (its NUL included): the
    header, the stamp, the string, padding (:func:`_pose_doubles_at`), 7 doubles."""
    return struct.Struct(f"<4siII{frame_bytes}s{_pose_doubles_at(frame_bytes) - 16 - frame_bytes}x7d")


def encode_pose_stamped(msg: PoseStamped) -> bytes:
    """Serialise a :class:`PoseStamped` (84 bytes for frame ``PSM1_base``).

    Packed with :mod:`struct` rather than through rosbags (byte for byte the same,
    ``tests/test_wire_codec.py``): the simulator writes two of these at 500 Hz and the controller one,
    and rosbags' message objects took 0.1-0.3 ms per message on a 2-core machine, 30 times this.
    """
    frame = msg.frame_id.encode("utf-8") + b"\x00"
    sec, nsec = seconds_to_stamp(msg.stamp)
    p, q = msg.position, msg.orientation
    return _pose_stamped_layout(len(frame)).pack(
        CDR_LE_HEADER, sec, nsec, len(frame), frame, float(p[0]), float(p[1]), float(p[2]),
        float(q[0]), float(q[1]), float(q[2]), float(q[3]))


_STAMP_AND_LENGTH = struct.Struct("<iII")
_SEVEN_DOUBLES = struct.Struct("<7d")


def decode_pose_stamped(data: bytes) -> PoseStamped:
    """Parse a ``geometry_msgs/msg/PoseStamped``; non-finite numbers are a :class:`DecodeError`.

    A well-formed little-endian message is read with :mod:`struct` (:func:`_pose_stamped_fast`); anything
    else goes through rosbags, which accepts or refuses it and names what is wrong.
    """
    fast = _pose_stamped_fast(data)
    return fast if fast is not None else _pose_stamped_general(data)


def _pose_stamped_fast(data: Any) -> PoseStamped | None:
    """The common case of :func:`decode_pose_stamped` without rosbags' message objects (a tenth of the time,
    at 500 Hz in the simulator and the controller): little-endian bytes with a NUL-terminated UTF-8 frame,
    finite numbers and ``nanosec`` below 1e9; None for anything else, which the general path decides
    (``tests/test_wire_codec.py`` holds the two to the same answers)."""
    if type(data) is not bytes or len(data) < 16 or data[:4] != CDR_LE_HEADER:
        return None
    sec, nsec, n = _STAMP_AND_LENGTH.unpack_from(data, 4)
    start = _pose_doubles_at(n)
    if n == 0 or nsec >= 1_000_000_000 or len(data) < start + 56 or data[15 + n] != 0:
        return None
    try:
        frame = data[16:15 + n].decode("utf-8")
    except UnicodeDecodeError:
        return None
    v = _SEVEN_DOUBLES.unpack_from(data, start)
    if not all(map(math.isfinite, v)):
        return None
    pos, quat = np.array(v[:3]), np.array(v[3:])
    pos.setflags(write=False)
    quat.setflags(write=False)
    return PoseStamped(pos, quat, stamp_to_seconds(sec, nsec), frame)


def _pose_stamped_general(data: bytes) -> PoseStamped:
    """:func:`decode_pose_stamped` through rosbags: any byte order, and the errors."""
    ros = _deserialize(data, POSE_STAMPED)
    pos = _finite(_point(ros.pose.position), "pose.position", POSE_STAMPED)
    quat = _finite(_quat(ros.pose.orientation), "pose.orientation", POSE_STAMPED)
    return PoseStamped(pos, quat, _stamp_of(ros.header, POSE_STAMPED), ros.header.frame_id)


# --------------------------------------------------------------------------------------------
# sensor_msgs/msg/JointState
# --------------------------------------------------------------------------------------------


def encode_joint_state(msg: JointState) -> bytes:
    """Serialise a :class:`JointState`."""
    ros = _cls(JOINT_STATE)(
        header=_header(msg.stamp, msg.frame_id),
        name=list(msg.name),
        position=np.ascontiguousarray(msg.position, dtype=np.float64),
        velocity=np.ascontiguousarray(msg.velocity, dtype=np.float64),
        effort=np.ascontiguousarray(msg.effort, dtype=np.float64),
    )
    return _serialize(ros, JOINT_STATE)


def decode_joint_state(data: bytes) -> JointState:
    """Parse a ``sensor_msgs/msg/JointState``; positions must be finite."""
    ros = _deserialize(data, JOINT_STATE)
    pos = _finite(list(ros.position), "position", JOINT_STATE)
    if len(ros.name) not in (0, len(pos)):
        raise DecodeError(f"{len(ros.name)} names for {len(pos)} positions", typename=JOINT_STATE)
    return JointState(
        tuple(ros.name),
        pos,
        np.array(ros.velocity, dtype=float),
        np.array(ros.effort, dtype=float),
        _stamp_of(ros.header, JOINT_STATE),
        ros.header.frame_id,
    )


# --------------------------------------------------------------------------------------------
# crtk_msgs/msg/OperatingState and crtk_msgs/msg/StringStamped
# --------------------------------------------------------------------------------------------


def encode_operating_state(msg: OperatingState) -> bytes:
    """Serialise an :class:`OperatingState`."""
    ros = _cls(OPERATING_STATE)(
        header=_header(msg.stamp, msg.frame_id),
        state=msg.state,
        is_homed=bool(msg.is_homed),
        is_busy=bool(msg.is_busy),
    )
    return _serialize(ros, OPERATING_STATE)


def decode_operating_state(data: bytes) -> OperatingState:
    """Parse a ``crtk_msgs/msg/OperatingState``."""
    ros = _deserialize(data, OPERATING_STATE)
    return OperatingState(
        ros.state,
        bool(ros.is_homed),
        bool(ros.is_busy),
        _stamp_of(ros.header, OPERATING_STATE),
        ros.header.frame_id,
    )


def encode_string_stamped(msg: StringStamped) -> bytes:
    """Serialise a :class:`StringStamped`."""
    ros = _cls(STRING_STAMPED)(header=_header(msg.stamp, msg.frame_id), string=msg.string)
    return _serialize(ros, STRING_STAMPED)


def decode_string_stamped(data: bytes) -> StringStamped:
    """Parse a ``crtk_msgs/msg/StringStamped``."""
    ros = _deserialize(data, STRING_STAMPED)
    return StringStamped(ros.string, _stamp_of(ros.header, STRING_STAMPED), ros.header.frame_id)


# --------------------------------------------------------------------------------------------
# vision_msgs/msg/Detection3DArray
# --------------------------------------------------------------------------------------------


def encode_detections(msg: DetectionArray) -> bytes:
    """Serialise a :class:`DetectionArray` as ``vision_msgs/msg/Detection3DArray``.

    Each detection carries one hypothesis (``results[0]``) whose ``class_id`` is the class
    name and whose pose is the box centre; the box is ``bbox.center`` and ``bbox.size``.
    """
    header = _header(msg.stamp, msg.frame_id)
    hyp_cls = _cls("vision_msgs/msg/ObjectHypothesis")
    hwp_cls = _cls("vision_msgs/msg/ObjectHypothesisWithPose")
    pwc_cls = _cls("geometry_msgs/msg/PoseWithCovariance")
    box_cls = _cls("vision_msgs/msg/BoundingBox3D")
    vec_cls = _cls("geometry_msgs/msg/Vector3")
    det_cls = _cls("vision_msgs/msg/Detection3D")
    dets = []
    for d in msg.detections:
        pose = _pose(d.position, d.orientation)
        hyp = hwp_cls(
            hypothesis=hyp_cls(class_id=d.class_id, score=float(d.score)),
            pose=pwc_cls(pose=pose, covariance=np.zeros(36)),
        )
        box = box_cls(
            center=pose, size=vec_cls(x=float(d.size[0]), y=float(d.size[1]), z=float(d.size[2]))
        )
        dets.append(det_cls(header=header, results=[hyp], bbox=box, id=d.id))
    ros = _cls(DETECTION3D_ARRAY)(header=header, detections=dets)
    return _serialize(ros, DETECTION3D_ARRAY)


#: how far from 1 a detection's quaternion's norm may be (float32 rounding passes, a zero quaternion does not)
QUATERNION_TOLERANCE = 1e-3


def decode_detections(data: bytes) -> DetectionArray:
    """Parse a ``vision_msgs/msg/Detection3DArray``.

    The class of a detection is its best-scoring hypothesis's ``class_id`` (``""`` if it has
    none); position, orientation and size come from ``bbox``. Non-finite boxes are an error, and so
    is an orientation whose norm is off 1 by more than :data:`QUATERNION_TOLERANCE` (an all-zero
    quaternion included: the box's axes would be unknown).
    """
    ros = _deserialize(data, DETECTION3D_ARRAY)
    out = []
    for i, d in enumerate(ros.detections):
        if d.results:
            best = max(
                d.results,
                key=lambda r: r.hypothesis.score if math.isfinite(r.hypothesis.score) else -1.0,
            )
            class_id, score = best.hypothesis.class_id, float(best.hypothesis.score)
        else:
            class_id, score = "", 0.0
        box = d.bbox
        pos = _finite(
            _point(box.center.position), f"detections[{i}].bbox.center.position", DETECTION3D_ARRAY
        )
        quat = _finite(
            _quat(box.center.orientation),
            f"detections[{i}].bbox.center.orientation",
            DETECTION3D_ARRAY,
        )
        norm = float(np.linalg.norm(quat))
        if abs(norm - 1.0) > QUATERNION_TOLERANCE:
            raise DecodeError(f"detections[{i}].bbox.center.orientation is not a unit quaternion (norm {norm:.6g})",
                              typename=DETECTION3D_ARRAY)
        size = _finite(
            [box.size.x, box.size.y, box.size.z], f"detections[{i}].bbox.size", DETECTION3D_ARRAY
        )
        out.append(Detection(class_id, pos, size, quat, score, d.id))
    return DetectionArray(tuple(out), _stamp_of(ros.header, DETECTION3D_ARRAY), ros.header.frame_id)


# --------------------------------------------------------------------------------------------
# std_msgs/msg/String
# --------------------------------------------------------------------------------------------


def encode_string(text: str) -> bytes:
    """Serialise a ``std_msgs/msg/String`` (``controller/status`` holds one JSON object)."""
    return _serialize(_cls(STRING)(data=text), STRING)


def decode_string(data: bytes) -> str:
    """Parse a ``std_msgs/msg/String`` into its text."""
    return _deserialize(data, STRING).data


# --------------------------------------------------------------------------------------------
# nav_msgs/msg/Path
# --------------------------------------------------------------------------------------------


@cache
def _pose_record(frame_len: int) -> np.dtype:
    """The CDR layout of a PoseStamped whose frame id takes ``frame_len`` bytes (with its NUL), 8-aligned."""
    head = 12 + frame_len  # sec, nanosec, string length, the string
    pose_at = head + (-head) % 8  # the pose's float64 values are 8-aligned
    return np.dtype({"names": ["sec", "nsec", "len", "frame", "pose"],
                     "formats": ["<i4", "<u4", "<u4", f"S{frame_len}", ("<f8", (7,))],
                     "offsets": [0, 4, 8, 12, pose_at], "itemsize": pose_at + 56})


def _pose_records(sec: np.ndarray, nsec: np.ndarray, frame: bytes, values: np.ndarray) -> bytes:
    """Consecutive CDR PoseStamped records, the first starting at an offset that is a multiple of 8."""
    rec = np.zeros(len(values), _pose_record(len(frame)))
    rec["sec"], rec["nsec"], rec["len"], rec["frame"], rec["pose"] = sec, nsec, len(frame), frame, values
    return rec.tobytes()


def encode_path(msg: TimedPath) -> bytes:
    """Serialise a :class:`TimedPath` as ``nav_msgs/msg/Path``; every pose gets the path's ``frame_id``.

    Written with numpy rather than through rosbags (byte for byte the same, ``tests/test_wire_codec.py``):
    the controller publishes a plan from its 500 Hz loop, and rosbags takes about 0.5 ms for 31 poses.
    """
    frame = msg.frame_id.encode("utf-8") + b"\x00"
    sec, nsec = seconds_to_stamps(np.concatenate([[msg.stamp], msg.stamps]))
    body = bytearray(struct.pack("<iII", sec[0], nsec[0], len(frame)))
    body += frame
    body += bytes(-len(body) % 4)
    n = msg.positions.shape[0]
    body += struct.pack("<I", n)
    values = np.concatenate([msg.positions, msg.orientations], axis=1)
    sec, nsec = sec[1:], nsec[1:]
    if n and len(body) % 8:  # the first pose starts 4 bytes off the 8-byte grid: its own padding
        head = len(body) + 12 + len(frame)
        body += struct.pack("<iII", sec[0], nsec[0], len(frame)) + frame + bytes(-head % 8)
        body += values[0].astype("<f8").tobytes()
        sec, nsec, values = sec[1:], nsec[1:], values[1:]
    body += _pose_records(sec, nsec, frame, values)
    return CDR_LE_HEADER + bytes(body)


def decode_path(data: bytes) -> TimedPath:
    """Parse a ``nav_msgs/msg/Path``; non-finite poses are a :class:`DecodeError`.

    The path's ``frame_id`` is its header's; the poses' own frame ids are not checked (ROS allows
    them to differ; wary writes the path's frame in every one).
    """
    ros = _deserialize(data, NAV_PATH)
    n = len(ros.poses)
    pos = _finite([_point(p.pose.position) for p in ros.poses], "poses[].pose.position", NAV_PATH)
    quat = _finite([_quat(p.pose.orientation) for p in ros.poses], "poses[].pose.orientation", NAV_PATH)
    stamps = [_stamp_of(p.header, NAV_PATH) for p in ros.poses]
    return TimedPath(pos.reshape(n, 3), np.array(stamps, float), quat.reshape(n, 4), _stamp_of(ros.header, NAV_PATH),
                     ros.header.frame_id)
