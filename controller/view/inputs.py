"""The keys the view reads, received as they come and decoded on the view's own thread.

Zenoh callbacks only keep the newest payload of each key (bytes and arrival time): a callback
never decodes and never raises. ``<arm>/measured_cp`` (500 Hz) goes into a one-slot ring
channel instead, so that the arm's stream costs the view nothing between two of its frames.
:meth:`ViewInbox.take` decodes what is new: a payload that does not decode, or a pose, obstacle
list or path in another frame than ``<arm>_base``, is dropped and counted by key and reason
(``malformed``, ``wrong frame``; a status that is not a JSON object is ``malformed``), and the
view goes on.
"""

from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass, field

from wary.controller.wire import codec, keys
from wary.controller.wire.counters import Counters
from wary.controller.wire.errors import DecodeError

POSE, OBSTACLES, STATUS, PLAN, NOMINAL = "measured_cp", "obstacles", "status", "plan", "nominal"
INPUTS = (POSE, OBSTACLES, STATUS, PLAN, NOMINAL)


@dataclass
class Received:
    """What :meth:`ViewInbox.take` decoded since the last call (None: nothing new)."""

    pose: codec.PoseStamped | None = None
    obstacles: codec.DetectionArray | None = None
    status: dict | None = None
    status_text: str | None = None
    plan: codec.TimedPath | None = None
    nominal: codec.TimedPath | None = None
    arrivals: dict[str, float] = field(default_factory=dict)


def view_keys(arm: str, namespace: str | None, obstacles_key: str) -> dict[str, str]:
    """The Zenoh key of each input."""
    return {POSE: keys.key(arm, keys.MEASURED_CP, namespace=namespace),
            OBSTACLES: keys.key(None, obstacles_key, namespace=namespace),
            STATUS: keys.key(None, keys.CONTROLLER_STATUS, namespace=namespace),
            PLAN: keys.key(None, keys.CONTROLLER_PLAN, namespace=namespace),
            NOMINAL: keys.key(None, keys.CONTROLLER_NOMINAL, namespace=namespace)}


class ViewInbox:
    """The newest payload of each input; :meth:`declare` subscribes, :meth:`take` decodes.

    Parameters
    ----------
    key_of: input name -> Zenoh key (:func:`view_keys`).
    frame_id: the arm's base frame, ``<arm>_base``: poses, obstacles and paths must be in it (or say none).
    """

    def __init__(self, key_of: dict[str, str], frame_id: str):
        self.key_of = dict(key_of)
        self.frame_id = frame_id
        self.received = Counters(INPUTS)
        self.dropped = {name: {} for name in INPUTS}
        self._lock = threading.Lock()
        self._latest: dict[str, tuple[bytes, float]] = {}
        self._pose_ring = None
        self._subs: list = []

    def declare(self, session) -> None:
        """Subscribe to every input on ``session``."""
        import zenoh

        self._pose_ring = session.declare_subscriber(self.key_of[POSE], zenoh.handlers.RingChannel(1))
        self._subs = [self._pose_ring] + [
            session.declare_subscriber(self.key_of[name], self._callback(name)) for name in INPUTS if name != POSE]

    def _callback(self, name: str):
        def on_sample(sample) -> None:
            arrival = time.monotonic()
            try:
                payload = sample.payload.to_bytes()
            except Exception:  # nothing from the network may stop the view
                payload = b""
            with self._lock:
                self._latest[name] = (payload, arrival)
                self.received.bump(name)
        return on_sample

    def put(self, name: str, payload: bytes, arrival: float | None = None) -> None:
        """Hand the inbox a payload as a callback would (tests, and the pose ring's samples)."""
        with self._lock:
            self._latest[name] = (payload, time.monotonic() if arrival is None else arrival)
            self.received.bump(name)

    def _drop(self, name: str, reason: str) -> None:
        d = self.dropped[name]
        d[reason] = d.get(reason, 0) + 1

    def take(self) -> Received:
        """Decode what arrived since the last call; drop and count what does not decode or is in another frame."""
        if self._pose_ring is not None:
            sample = self._pose_ring.try_recv()
            if sample is not None:
                self.put(POSE, sample.payload.to_bytes())
        with self._lock:
            latest, self._latest = self._latest, {}
        out = Received(arrivals={name: arrival for name, (_, arrival) in latest.items()})
        for name, (payload, _) in latest.items():
            try:
                self._decode(name, payload, out)
            except DecodeError:
                self._drop(name, "malformed")
        return out

    def _decode(self, name: str, payload: bytes, out: Received) -> None:
        if name == STATUS:
            text = codec.decode_string(payload)
            try:
                doc = json.loads(text)
            except ValueError:
                doc = None
            if not isinstance(doc, dict):
                self._drop(name, "malformed")
                return
            out.status, out.status_text = doc, text
            return
        decode = {POSE: codec.decode_pose_stamped, OBSTACLES: codec.decode_detections,
                  PLAN: codec.decode_path, NOMINAL: codec.decode_path}[name]
        msg = decode(payload)
        if msg.frame_id not in ("", self.frame_id):
            self._drop(name, "wrong frame")
            return
        setattr(out, name if name != POSE else "pose", msg)

    def dropped_snapshot(self) -> dict[str, dict[str, int]]:
        return {name: dict(d) for name, d in self.dropped.items()}

    def close(self) -> None:
        for sub in self._subs:
            try:
                sub.undeclare()
            except Exception:
                pass
        self._subs = []
        self._pose_ring = None
