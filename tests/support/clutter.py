"""A cluttered perception stream, as a detector would send it: far and near detections at a fixed rate.

Used by ``bench/clutter.py`` and ``tests/integration/test_clutter.py``. Positions are in the arm's
base frame (m); a planar model's task coordinates are mapped with its plane origin.

* :func:`far_detections`: ``n`` objects at least ``clearance`` (30 cm) outside the model's workspace
  box: they cannot matter to any motion inside it;
* :func:`near_detections`: ``n`` markers beside a nominal path (``offsets`` from it, never within
  ``keep_clear`` of its ends), inside the reach of every class they are given;
* :class:`ClutterPublisher`: a thread that publishes ``Detection3DArray`` messages at ``rate`` Hz,
  each a fresh stamp on one of a few pre-encoded variants whose positions differ by the detector's
  noise (so that consecutive messages are never byte-identical), with the near set changeable while
  it runs.

Encoding 1000 detections with rosbags takes about 0.1 s, so the variants are encoded once; each
message then only gets its header stamp rewritten (bytes 4-12 of the CDR payload: int32 sec,
uint32 nanosec, little endian).
"""

from __future__ import annotations

import struct
import threading
import time
from collections.abc import Sequence

import numpy as np
from wary.controller.wire import codec

FAR_LABELS = ("cat", "chair", "marker", "gauze", "clip", "needle_driver")  # the last three are unknown labels
NOISE = 0.001  # m, a detector's position noise between two messages


def far_detections(lower, upper, n: int, rng: np.random.Generator, *, plane_origin=None, clearance: float = 0.30,
                   spread: float = 0.30) -> list[codec.Detection]:
    """``n`` detections at least ``clearance`` m (up to ``clearance + spread``) outside the box [lower, upper].

    ``lower``, ``upper``: (d,) the model's workspace box in task coordinates, m; ``plane_origin`` (3,)
    maps a planar (d = 2) box into the base frame (the detections get heights within 5 cm of the plane).
    """
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    d = lo.shape[0]
    centre, half_diag = 0.5 * (lo + hi), 0.5 * float(np.linalg.norm(hi - lo))
    out = []
    for i in range(n):
        u = rng.normal(size=d)
        u /= np.linalg.norm(u)
        # |p - centre| - half_diag is a lower bound on the distance from p to the box
        p = centre + u * (half_diag + clearance + spread * rng.uniform())
        base = _to_base(p, plane_origin, rng)
        size = np.full(3, 0.01) if i % 2 else np.zeros(3)
        out.append(codec.Detection(FAR_LABELS[i % len(FAR_LABELS)], base, size, id=f"far_{i}"))
    return out


def near_detections(path: np.ndarray, n: int, *, plane_origin=None, offsets: Sequence[float] = (0.035, 0.05),
                    keep_clear: float = 0.05, label: str = "marker", prefix: str = "near") -> list[codec.Detection]:
    """``n`` detections beside ``path`` (K+1, d) m, task coordinates: spread along its arc, alternating
    sides, at the given lateral ``offsets`` (m), none within ``keep_clear`` m of its start or goal."""
    P = np.asarray(path, float)
    d = P.shape[1]
    seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    out = []
    for i in range(n):
        frac = (i + 0.5) / max(n, 1)
        target = keep_clear + frac * (s[-1] - 2 * keep_clear)
        k = int(np.clip(np.searchsorted(s, target), 1, len(P) - 1))
        tangent = (P[k] - P[k - 1]) / max(seg[k - 1], 1e-12)
        normal = np.array([-tangent[1], tangent[0]]) if d == 2 else np.cross(tangent, [0.0, 0.0, 1.0])
        normal /= max(np.linalg.norm(normal), 1e-12)
        side = 1.0 if i % 2 == 0 else -1.0
        p = P[k] + side * offsets[(i // 2) % len(offsets)] * normal
        out.append(codec.Detection(label, _to_base(p, plane_origin, None), np.zeros(3), id=f"{prefix}_{i}"))
    return out


def _to_base(p: np.ndarray, plane_origin, rng: np.random.Generator | None) -> np.ndarray:
    if p.shape[0] == 3:
        return p
    z = 0.0 if rng is None else rng.uniform(-0.05, 0.05)
    return np.asarray(plane_origin, float) + np.array([p[0], p[1], z])


def jittered(dets: Sequence[codec.Detection], rng: np.random.Generator, noise: float = NOISE) -> list[codec.Detection]:
    """The same detections moved by Gaussian noise of ``noise`` m per axis (a detector's next frame)."""
    return [codec.Detection(d.class_id, d.position + rng.normal(0.0, noise, 3), d.size, id=d.id) for d in dets]


def encode(dets: Sequence[codec.Detection], frame_id: str = "PSM1_base") -> bytes:
    """One ``Detection3DArray`` payload (its stamp is rewritten at each publication)."""
    return codec.encode_detections(codec.DetectionArray(tuple(dets), time.time(), frame_id))


def restamped(payload: bytes, stamp: float) -> bytes:
    """``payload`` with its header stamp set to ``stamp`` (s)."""
    sec, nsec = codec.seconds_to_stamp(stamp)
    return payload[:4] + struct.pack("<iI", sec, nsec) + payload[12:]


class ClutterPublisher:
    """Publishes ``far`` + ``near`` detections on ``key`` at ``rate`` Hz from a thread (start, then close).

    Parameters
    ----------
    session: an open Zenoh session. key: the controller's ``--obstacles-key``.
    far, near: the detections (base frame); :meth:`set_near` replaces the near ones while running.
    rate: messages per second. variants: how many noisy copies are encoded and cycled through.
    """

    def __init__(self, session, key: str, far: Sequence[codec.Detection], near: Sequence[codec.Detection] = (),
                 rate: float = 10.0, variants: int = 6, seed: int = 0):
        import zenoh

        self._pub = session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK)
        self.rate = float(rate)
        self._rng = np.random.default_rng(seed)
        self._far = [jittered(far, self._rng) for _ in range(variants)]
        self._lock = threading.Lock()
        self._payloads: list[bytes] = []
        self.set_near(near)
        self.sent = 0
        self.late = 0  # publications more than a period behind their schedule
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="clutter", daemon=True)

    def set_near(self, near: Sequence[codec.Detection]) -> None:
        """Publish ``near`` (with the far ones) from the next message on."""
        payloads = [encode([*f, *jittered(near, self._rng)]) for f in self._far]
        with self._lock:
            self._payloads = payloads

    def start(self) -> ClutterPublisher:
        self._thread.start()
        return self

    def _run(self) -> None:
        period = 1.0 / self.rate
        t_next = time.monotonic()
        while not self._stop.is_set():
            with self._lock:
                payload = self._payloads[self.sent % len(self._payloads)]
            self._pub.put(restamped(payload, time.time()))
            self.sent += 1
            t_next += period
            wait = t_next - time.monotonic()
            if wait < -period:
                self.late += 1
                t_next = time.monotonic()  # paced by the clock: a late wake-up is not made up for
            elif wait > 0:
                self._stop.wait(wait)

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        try:
            self._pub.undeclare()
        except Exception:
            pass
