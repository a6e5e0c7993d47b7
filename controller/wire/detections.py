"""``vision_msgs/Detection3DArray`` decoded in bounded time: a compiled CDR reader for perception's lists.

:func:`wary.controller.wire.codec.decode_detections` builds every nested message through rosbags
(about 0.1 ms per detection here: a list of 1000 takes 0.1 s). The controller's perception worker
decodes with :func:`decode_detection_table` instead: one numba pass over the bytes (no GIL held)
that reads only what the controller uses into arrays, and **stops after ``max_detections``**, so a
message of any length costs at most that many detections' work; the declared count is reported
(``total``) and the rest is never read (nor checked). :func:`peek_header` reads the stamp and frame
alone, for the stamp filter in a Zenoh callback.

Semantics are those of ``codec.decode_detections`` (``tests/test_detection_table.py`` compares the
two on random and mutated messages): little- and big-endian CDR after the 4-byte encapsulation
header, alignment relative to its end, strings with a length counting their NUL terminator and
valid UTF-8; a detection's class is its best-scoring hypothesis's ``class_id`` (the first of the
highest, a non-finite score counting as -1; ``""`` without hypotheses); the box centre, orientation
and size must be finite, the orientation a unit quaternion (``codec.QUATERNION_TOLERANCE``);
``header.stamp.nanosec`` below 1e9; at most 3 bytes of padding may follow a message read to its end
(rosbags' rule). A sequence that cannot fit in the bytes left is refused
at once. Malformed bytes raise
:class:`~wary.controller.wire.errors.DecodeError` and nothing else.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np
from numba import njit
from wary.controller.wire.codec import DETECTION3D_ARRAY, QUATERNION_TOLERANCE, Detection, stamp_to_seconds
from wary.controller.wire.errors import DecodeError

#: the fewest bytes one Detection3D can take: header (stamp 8, empty frame_id 5), results count 4,
#: bbox 80, empty id 5; a declared count that cannot fit in the bytes left is refused
MIN_DETECTION_BYTES = 102

OK, SHORT, BAD_STRING, TOO_MANY, BAD_POSITION, BAD_ORIENTATION, BAD_SIZE, TRAILING, NOT_UNIT = range(9)
_ERRORS = {SHORT: "the message ends inside detections[{i}] (offset {p})",
           BAD_STRING: "invalid string length, missing terminator or invalid UTF-8 in detections[{i}] (offset {p})",
           TOO_MANY: "a sequence of {n} elements cannot fit in the bytes left (offset {p})",
           BAD_POSITION: "detections[{i}].bbox.center.position holds NaN or infinity",
           BAD_ORIENTATION: "detections[{i}].bbox.center.orientation holds NaN or infinity",
           BAD_SIZE: "detections[{i}].bbox.size holds NaN or infinity",
           TRAILING: "more than 3 bytes after the end of the message (offset {p})",
           NOT_UNIT: "detections[{i}].bbox.center.orientation is not a unit quaternion"}


@njit(cache=True, nogil=True)
def _u32(buf, p, little):
    if little:
        return np.int64(buf[p]) | (np.int64(buf[p + 1]) << 8) | (np.int64(buf[p + 2]) << 16) | \
            (np.int64(buf[p + 3]) << 24)
    return np.int64(buf[p + 3]) | (np.int64(buf[p + 2]) << 8) | (np.int64(buf[p + 1]) << 16) | \
        (np.int64(buf[p]) << 24)


@njit(cache=True, nogil=True)
def _f64(buf, p, little, scratch, view):
    for k in range(8):
        scratch[k] = buf[p + k] if little else buf[p + 7 - k]
    return view[0]


@njit(cache=True, nogil=True)
def _utf8(buf, i, end):
    """True when bytes [i, end) are valid UTF-8 (as Python's ``bytes.decode`` judges: no overlong forms,
    no surrogates, nothing above U+10FFFF)."""
    while i < end:
        c = buf[i]
        if c < 0x80:
            i += 1
            continue
        if 0xC2 <= c <= 0xDF:
            k, lo, hi = 1, 0x80, 0xBF
        elif c == 0xE0:
            k, lo, hi = 2, 0xA0, 0xBF
        elif c == 0xED:
            k, lo, hi = 2, 0x80, 0x9F
        elif 0xE1 <= c <= 0xEF:
            k, lo, hi = 2, 0x80, 0xBF
        elif c == 0xF0:
            k, lo, hi = 3, 0x90, 0xBF
        elif 0xF1 <= c <= 0xF3:
            k, lo, hi = 3, 0x80, 0xBF
        elif c == 0xF4:
            k, lo, hi = 3, 0x80, 0x8F
        else:
            return False
        if i + k >= end or not (lo <= buf[i + 1] <= hi):
            return False
        for j in range(2, k + 1):
            if not (0x80 <= buf[i + j] <= 0xBF):
                return False
        i += k + 1
    return True


@njit(cache=True, nogil=True)
def _string(buf, p, little, out):
    """A string at p (aligned to 4 first): its text's offset and length into ``out``; the next position,
    or -1 past the end, -2 for a bad length, terminator or UTF-8 (every string read is checked, as
    rosbags decodes every one, whether the controller uses it or not)."""
    n = buf.shape[0]
    p = (p + 3) & ~3
    if p + 4 > n:
        return -1
    size = _u32(buf, p, little)
    end = p + 4 + size
    if size < 1 or end > n or buf[end - 1] != 0 or not _utf8(buf, p + 4, end - 1):
        return -2
    out[0] = p + 4
    out[1] = size - 1
    return end


@njit(cache=True, nogil=True)
def _scan(buf, little, max_n, position, orientation, size, score, strings, header):
    """Read a Detection3DArray body (after the encapsulation header) into the arrays, at most ``max_n`` detections.

    ``position`` (max_n, 3), ``orientation`` (max_n, 4), ``size`` (max_n, 3), ``score`` (max_n,) float64;
    ``strings`` (max_n, 4) int64: label offset and length, id offset and length; ``header`` (6,) int64:
    sec, nanosec, frame_id offset, frame_id length, declared count, detections read. Returns
    (status, offset, detection index) where status is OK or an error code.
    """
    n = buf.shape[0]
    scratch = np.empty(8, np.uint8)
    view = scratch.view(np.float64)
    s2 = np.empty(2, np.int64)
    if n < 8:
        return SHORT, n, -1
    header[0] = _u32(buf, 0, little)
    header[1] = _u32(buf, 4, little)
    p = _string(buf, 8, little, s2)
    if p < 0:
        return SHORT if p == -1 else BAD_STRING, 8, -1
    header[2], header[3] = s2[0], s2[1]
    p = (p + 3) & ~3
    if p + 4 > n:
        return SHORT, p, -1
    total = _u32(buf, p, little)
    header[4] = total
    p += 4
    if total * MIN_DETECTION_BYTES > n - p:
        return TOO_MANY, p, -1
    count = min(total, max_n)
    for i in range(count):
        p = (p + 3) & ~3  # the detection's header: stamp, frame_id
        if p + 8 > n:
            return SHORT, p, i
        p = _string(buf, p + 8, little, s2)
        if p < 0:
            return SHORT if p == -1 else BAD_STRING, p, i
        p = (p + 3) & ~3  # results
        if p + 4 > n:
            return SHORT, p, i
        n_results = _u32(buf, p, little)
        p += 4
        if n_results * 4 > n - p:
            return TOO_MANY, p, i
        best_key = -np.inf
        strings[i, 0] = 0
        strings[i, 1] = 0
        score[i] = 0.0
        for _ in range(n_results):
            p = _string(buf, p, little, s2)  # hypothesis.class_id
            if p < 0:
                return SHORT if p == -1 else BAD_STRING, p, i
            p = (p + 7) & ~7
            if p + 8 + 43 * 8 > n:  # score, then the pose (7) and its covariance (36)
                return SHORT, p, i
            sc = _f64(buf, p, little, scratch, view)
            key = sc if np.isfinite(sc) else -1.0
            if key > best_key:
                best_key = key
                strings[i, 0], strings[i, 1] = s2[0], s2[1]
                score[i] = sc
            p += 8 + 43 * 8
        p = (p + 7) & ~7  # bbox: centre position, orientation, size
        if p + 80 > n:
            return SHORT, p, i
        for k in range(3):
            position[i, k] = _f64(buf, p + 8 * k, little, scratch, view)
        for k in range(4):
            orientation[i, k] = _f64(buf, p + 24 + 8 * k, little, scratch, view)
        for k in range(3):
            size[i, k] = _f64(buf, p + 56 + 8 * k, little, scratch, view)
        p += 80
        p = _string(buf, p, little, s2)  # id
        if p < 0:
            return SHORT if p == -1 else BAD_STRING, p, i
        strings[i, 2], strings[i, 3] = s2[0], s2[1]
        for k in range(3):
            if not np.isfinite(position[i, k]):
                return BAD_POSITION, p, i
        norm2 = 0.0
        for k in range(4):
            if not np.isfinite(orientation[i, k]):
                return BAD_ORIENTATION, p, i
            norm2 += orientation[i, k] * orientation[i, k]
        for k in range(3):
            if not np.isfinite(size[i, k]):
                return BAD_SIZE, p, i
        if abs(np.sqrt(norm2) - 1.0) > QUATERNION_TOLERANCE:
            return NOT_UNIT, p, i
        header[5] = i + 1
    if count == total and n - p > 3:  # padding to a multiple of 4 only, as rosbags reads it
        return TRAILING, p, -1
    return OK, p, -1


@dataclass(frozen=True)
class DetectionTable:
    """The detections of one message as arrays (base frame, m), at most the decoder's ``max_detections``.

    Parameters
    ----------
    labels, ids: (n,) each detection's class name (best hypothesis) and tracking id.
    position: (n, 3) box centres, m. size: (n, 3) box extents, m (zeros: none). orientation: (n, 4)
        xyzw. score: (n,) the best hypothesis's score.
    stamp: the header's stamp, s. frame_id: the header's frame. total: the count the message declares
        (more than n when it was truncated).
    """

    labels: tuple[str, ...]
    ids: tuple[str, ...]
    position: np.ndarray
    size: np.ndarray
    orientation: np.ndarray
    score: np.ndarray
    stamp: float = 0.0
    frame_id: str = ""
    total: int = 0

    def __len__(self) -> int:
        return len(self.labels)

    @property
    def truncated(self) -> int:
        """How many of the message's detections were not read."""
        return self.total - len(self.labels)

    def same_detections(self, other: DetectionTable) -> bool:
        """True when ``other`` holds exactly the same detections (labels, ids, boxes, scores, frame), whatever
        its stamp: a static scene published again."""
        return (self.labels == other.labels and self.ids == other.ids and self.frame_id == other.frame_id
                and self.total == other.total and np.array_equal(self.position, other.position)
                and np.array_equal(self.size, other.size) and np.array_equal(self.orientation, other.orientation)
                and np.array_equal(self.score, other.score))

    @classmethod
    def of(cls, detections, stamp: float = 0.0, frame_id: str = "") -> DetectionTable:
        """The table of :class:`~wary.controller.wire.codec.Detection` objects (tests, scripts)."""
        dets = tuple(detections)
        n = len(dets)
        return cls(tuple(d.class_id for d in dets), tuple(d.id for d in dets),
                   np.array([d.position for d in dets], float).reshape(n, 3),
                   np.array([d.size for d in dets], float).reshape(n, 3),
                   np.array([d.orientation for d in dets], float).reshape(n, 4),
                   np.array([d.score for d in dets], float).reshape(n), stamp, frame_id, n)

    def detections(self) -> tuple[Detection, ...]:
        """The same detections as :class:`~wary.controller.wire.codec.Detection` objects."""
        return tuple(Detection(lab, p, s, q, float(sc), i) for lab, i, p, s, q, sc in zip(
            self.labels, self.ids, self.position, self.size, self.orientation, self.score, strict=True))


def _body(data) -> tuple[bytes, np.ndarray, bool]:
    """(the payload as bytes, its body after the encapsulation header as uint8, little endian)."""
    if not isinstance(data, bytes | bytearray | memoryview):
        raise DecodeError(f"expected bytes, got {type(data).__name__}", typename=DETECTION3D_ARRAY)
    raw = bytes(data)
    if len(raw) < 4:
        raise DecodeError(f"payload of {len(raw)} bytes is shorter than the CDR header", typename=DETECTION3D_ARRAY)
    if raw[0] != 0 or raw[1] not in (0, 1):
        raise DecodeError(f"expected CDR encapsulation 00 01 (or 00 00), got {raw[:2].hex(' ')}",
                          typename=DETECTION3D_ARRAY)
    return raw, np.frombuffer(raw, np.uint8, offset=4), raw[1] == 1


def _texts(raw: bytes, spans: np.ndarray, what: str) -> tuple[str, ...]:
    """The strings at body offsets and lengths ``spans`` (n, 2), decoded as UTF-8."""
    try:
        return tuple(raw[4 + o:4 + o + k].decode() for o, k in np.ascontiguousarray(spans).tolist())
    except UnicodeDecodeError as exc:
        raise DecodeError(f"malformed CDR ({what}: {exc})", typename=DETECTION3D_ARRAY) from None


def _stamp(sec: int, nanosec: int) -> float:
    if nanosec >= 1_000_000_000:
        raise DecodeError(f"header.stamp.nanosec {nanosec} is not below 1e9", typename=DETECTION3D_ARRAY)
    return stamp_to_seconds(sec - (1 << 32) if sec >= 1 << 31 else sec, nanosec)


def peek_header(data) -> tuple[float, str]:
    """The message's header alone: (stamp s, frame_id); a few microseconds whatever the length."""
    raw, body, little = _body(data)
    if body.shape[0] < 12:
        raise DecodeError("the message ends inside its header", typename=DETECTION3D_ARRAY)
    sec, nsec, size = struct.unpack("<III" if little else ">III", raw[4:16])
    end = 12 + size
    if size < 1 or end > body.shape[0] or body[end - 1] != 0:
        raise DecodeError("invalid header.frame_id length or missing terminator", typename=DETECTION3D_ARRAY)
    return _stamp(sec, nsec), _texts(raw, np.array([[12, size - 1]]), "header.frame_id")[0]


def decode_detection_table(data, max_detections: int | None = None) -> DetectionTable:
    """Parse a ``vision_msgs/msg/Detection3DArray``, reading at most ``max_detections`` detections (None: all).

    Raises :class:`~wary.controller.wire.errors.DecodeError` on malformed bytes (within what is read).
    """
    raw, body, little = _body(data)
    cap = body.shape[0] // MIN_DETECTION_BYTES + 1  # no message holds more
    m = cap if max_detections is None else max(0, min(int(max_detections), cap))
    position, orientation, size = np.empty((m, 3)), np.empty((m, 4)), np.empty((m, 3))
    score = np.empty(m)
    strings = np.zeros((m, 4), np.int64)
    header = np.zeros(6, np.int64)
    status, offset, index = _scan(body, little, m, position, orientation, size, score, strings, header)
    if status != OK:
        raise DecodeError(_ERRORS[status].format(i=index, p=offset + 4, n=header[4]), typename=DETECTION3D_ARRAY)
    stamp = _stamp(int(header[0]), int(header[1]))
    frame_id = _texts(raw, header[None, 2:4], "header.frame_id")[0]
    n = int(header[5])
    labels = _texts(raw, strings[:n, :2], "a detection's class_id")
    ids = _texts(raw, strings[:n, 2:], "a detection's id")
    out = [position[:n], size[:n], orientation[:n], score[:n]]
    for a in out:
        a.setflags(write=False)
    return DetectionTable(labels, ids, *out, stamp, frame_id, int(header[4]))
