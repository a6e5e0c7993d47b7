"""Turning a stream of ``measured_cp`` samples into a demonstration (pure: no I/O).

:class:`Recording` collects ``(stamp, position)`` pairs (seconds on the sender's clock, metres in
``PSM1_base``) and the latest ``scene/obstacles``; :meth:`Recording.demonstration` returns the
times, positions and obstacles that ``write_demonstration`` takes, optionally projected onto a
scene plane (``dims=2``, see ``controller/formats/plane.py``), thinned to a rate and with the still
head and tail trimmed.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np
from wary.controller.base.errors import InputError
from wary.controller.formats.plane import to_plane
from wary.controller.formats.scene import ObstacleSpec
from wary.controller.wire.codec import DetectionArray

STILL_TOLERANCE = 0.0005  # m: samples within this of the first (last) one are "still"


@dataclass(frozen=True)
class DemoData:
    """A recorded demonstration: ``t`` (n,) s from 0, ``x`` (n, d) m, obstacles, frame."""

    t: np.ndarray
    x: np.ndarray
    obstacles: tuple[ObstacleSpec, ...]
    frame: str | None


def thin(t: np.ndarray, x: np.ndarray, rate: float | None) -> tuple[np.ndarray, np.ndarray]:
    """Keep samples at least ``1/rate`` s apart (always the first and the last); None keeps all.

    Parameters
    ----------
    t: (n,) increasing times, s.  x: (n, d) positions.  rate: Hz or None.
    """
    if rate is None or len(t) < 3:
        return t, x
    period = 1.0 / rate
    # wall-clock stamps (~1.7e9 s) carry ~0.2 us of rounding: a tolerance of 1e-9 s would skip a sample
    slack = 1e-3 * period
    keep = [0]
    for i in range(1, len(t) - 1):
        if t[i] - t[keep[-1]] >= period - slack:
            keep.append(i)
    if t[-1] - t[keep[-1]] < period / 2 and len(keep) > 1:
        keep[-1] = len(t) - 1
    else:
        keep.append(len(t) - 1)
    idx = np.array(keep)
    return t[idx], x[idx]


def trim_still(
    t: np.ndarray, x: np.ndarray, tol: float = STILL_TOLERANCE
) -> tuple[np.ndarray, np.ndarray]:
    """Drop the still head and tail: keep from the last sample within ``tol`` m of the first
    one before motion starts, to the first sample within ``tol`` of the last one after it ends."""
    if len(t) < 3:
        return t, x
    moved = np.linalg.norm(x - x[0], axis=1) > tol
    if not moved.any():
        return t[:1], x[:1]
    start = max(int(np.argmax(moved)) - 1, 0)
    settled = np.linalg.norm(x - x[-1], axis=1) > tol
    end = len(t) - int(np.argmax(settled[::-1]))  # one past the last moving sample
    end = min(end + 1, len(t))
    return t[start:end], x[start:end]


def obstacles_from_detections(
    detections: DetectionArray | None, dims: int, plane_origin: np.ndarray | None
) -> tuple[ObstacleSpec, ...]:
    """Obstacles of a ``scene/obstacles`` message, 3-D or projected onto the plane (``dims=2``)."""
    if detections is None:
        return ()
    out = []
    for d in detections.detections:
        pos = np.asarray(d.position, dtype=float)
        if dims == 2:
            pos = to_plane(pos[None, :], plane_origin)[0]
        size = tuple(float(s) for s in d.size) if np.any(np.asarray(d.size) > 0) else None
        out.append(
            ObstacleSpec(
                **{
                    "class": d.class_id or "unknown",
                    "position": tuple(float(p) for p in pos),
                    "size": size,
                }
            )
        )
    return tuple(out)


class Recording:
    """Thread-safe collector of ``measured_cp`` samples and ``scene/obstacles``.

    Samples with a zero stamp (invalid) or a stamp not after the previous one are skipped and
    counted in ``skipped``.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._t: list[float] = []
        self._x: list[np.ndarray] = []
        self.frame: str | None = None
        self.detections: DetectionArray | None = None
        self.obstacle_changes = 0
        self.skipped = 0

    def add_pose(self, stamp: float, position: np.ndarray, frame_id: str = "") -> bool:
        """Add one sample: ``stamp`` s, ``position`` (3,) m; returns whether it was kept."""
        with self._lock:
            if stamp == 0.0 or (self._t and stamp <= self._t[-1]):
                self.skipped += 1
                return False
            self._t.append(float(stamp))
            self._x.append(np.asarray(position, dtype=float).reshape(3))
            if self.frame is None and frame_id:
                self.frame = frame_id
            return True

    def set_detections(self, detections: DetectionArray) -> None:
        """Remember the latest obstacles; count changes of classes or positions (> 1 mm)."""
        with self._lock:
            old = self.detections
            if old is not None and not _same_obstacles(old, detections):
                self.obstacle_changes += 1
            self.detections = detections

    def __len__(self) -> int:
        with self._lock:
            return len(self._t)

    @property
    def duration(self) -> float:
        with self._lock:
            return self._t[-1] - self._t[0] if len(self._t) > 1 else 0.0

    def demonstration(
        self,
        *,
        dims: int = 3,
        plane_origin: np.ndarray | None = None,
        rate: float | None = None,
        trim: bool = True,
    ) -> DemoData:
        """The recorded demonstration.

        Parameters
        ----------
        dims: 3 keeps ``PSM1_base`` coordinates; 2 projects onto the plane through ``plane_origin``.
        plane_origin: (3,) m, required for ``dims=2``.
        rate: thin to at most this many samples per second (Hz), or None for all.
        trim: drop the still head and tail.
        """
        if dims not in (2, 3):
            raise InputError(f"expected 2 or 3, got {dims}", field="--dims")
        if dims == 2 and plane_origin is None:
            raise InputError("a 2-D recording needs a plane origin", field="--plane-origin")
        with self._lock:
            t = np.array(self._t, dtype=float)
            x = np.array(self._x, dtype=float).reshape(-1, 3)
            detections = self.detections
            frame = self.frame
        if len(t) < 2:
            raise InputError(
                f"expected at least 2 measured_cp samples, got {len(t)}", field="measured_cp"
            )
        if trim:
            t, x = trim_still(t, x)
            if len(t) < 2:
                raise InputError(
                    "the arm did not move: nothing to record after trimming (use --no-trim)",
                    field="measured_cp",
                )
        t, x = thin(t, x, rate)
        t = t - t[0]
        if dims == 2:
            x = to_plane(x, plane_origin)
            frame = None
        return DemoData(t, x, obstacles_from_detections(detections, dims, plane_origin), frame)


def _same_obstacles(a: DetectionArray, b: DetectionArray) -> bool:
    if len(a.detections) != len(b.detections):
        return False
    for da, db in zip(a.detections, b.detections, strict=True):
        if (
            da.class_id != db.class_id
            or np.linalg.norm(np.asarray(da.position) - np.asarray(db.position)) > 1e-3
        ):
            return False
    return True
