"""The sweep orchestrator's Zenoh peer: the controller client plus the simulator's sweep keys.

Adds to :class:`~wary.controller.client.controller.ControllerClient` a subscriber to
``<arm>/sim/objects`` (the loose objects' poses, touches and ``in_pan``), a recorder of
``scene/obstacles`` (each object's track while recording), its relay on ``sweep/obstacles`` without
the crumbs a stroke is not for (:meth:`SweepClient.focus`), and a publisher of
``<arm>/sim/place_objects`` (formats in :mod:`wary.controller.tasks.sweep.wire`). Callbacks only store
what arrives, and relay.
"""

from __future__ import annotations

import json
import time
from dataclasses import replace

import numpy as np
from wary.controller.client.controller import ControllerClient, wait_until
from wary.controller.tasks.sweep.wire import FOCUS_KEY, SIM_OBJECTS, SIM_PLACE_OBJECTS, focused
from wary.controller.wire import codec, keys
from wary.controller.wire.errors import DecodeError


class SweepClient(ControllerClient):
    """A peer connected to ``endpoints`` (the simulator's and the controller's listeners)."""

    def __init__(self, endpoints, arm: str = "PSM1", focus_class: str | None = None):
        super().__init__(endpoints, arm)
        self.focus_class = focus_class  # the class whose other objects a stroke's relay leaves out (None: no relay)
        self._focus: str | None = None
        self.relayed = 0  # scene/obstacles messages relayed on sweep/obstacles
        self.narrowed = 0  # ... of them without some crumbs
        self.objects: dict | None = None
        self.tracks: list[tuple[float, dict[str, np.ndarray]]] = []  # (arrival, id -> position), while recording
        k = keys.key
        if focus_class is not None:  # before the subscriber that relays to it
            self._pubs[FOCUS_KEY] = self.session.declare_publisher(k(None, FOCUS_KEY))
        self._subs += [
            self.session.declare_subscriber(k(arm, SIM_OBJECTS), self._on_objects),
            self.session.declare_subscriber(k(None, keys.SCENE_OBSTACLES), self._on_detections),
        ]
        import zenoh

        self._pubs[SIM_PLACE_OBJECTS] = self.session.declare_publisher(
            k(arm, SIM_PLACE_OBJECTS), congestion_control=zenoh.CongestionControl.BLOCK)

    def focus(self, oid: str | None) -> None:
        """Relay, from the next ``scene/obstacles`` on, only object ``oid`` of :attr:`focus_class` (None: all)."""
        with self._lock:
            self._focus = oid

    def _on_objects(self, sample) -> None:
        try:
            doc = json.loads(codec.decode_string(sample.payload.to_bytes()))
        except (DecodeError, ValueError):
            return
        with self._lock:
            self.objects = doc

    def _on_detections(self, sample) -> None:
        relay = self.focus_class is not None
        if not (self.recording or relay):
            return
        t = time.monotonic()
        payload = sample.payload.to_bytes()
        try:
            msg = codec.decode_detections(payload)
        except DecodeError:
            if relay:  # the controller judges it, as it would the camera's own message
                self._pubs[FOCUS_KEY].put(payload)
            return
        with self._lock:
            if self.recording:
                self.tracks.append((t, {d.id: np.array(d.position) for d in msg.detections}))
            focus = self._focus
        if relay:
            kept = focused(msg.detections, self.focus_class, focus)
            if len(kept) < len(msg.detections):
                payload = codec.encode_detections(replace(msg, detections=kept))
                self.narrowed += 1
            self._pubs[FOCUS_KEY].put(payload)
            self.relayed += 1

    def start_recording(self) -> None:
        with self._lock:
            self.tracks = []
        super().start_recording()

    def place(self, seq: int, objects: dict[str, tuple[np.ndarray, float]]) -> None:
        """Ask the simulator to put objects (id -> ((x, y) m in ``PSM1_base``, yaw rad)) at rest on the table."""
        doc = {"seq": int(seq), "objects": {oid: {"position": [float(v) for v in np.asarray(xy)[:2]], "yaw": float(yaw)}
                                            for oid, (xy, yaw) in objects.items()}}
        self._pubs[SIM_PLACE_OBJECTS].put(codec.encode_string(json.dumps(doc)))

    def wait_placed(self, seq: int, timeout: float, still: float = 0.002) -> dict | None:
        """Wait until the simulator reports placement ``seq`` with every object slower than ``still`` m/s."""
        def done() -> bool:
            o = self.objects
            return o is not None and o.get("placement") == seq and all(x["speed"] < still for x in o["objects"])

        return self.objects if wait_until(done, timeout) else None

    def fresh_objects(self, timeout: float = 2.0) -> dict | None:
        """The next ``sim/objects`` report published after now (None on timeout)."""
        with self._lock:
            self.objects = None
        wait_until(lambda: self.objects is not None, timeout)
        return self.objects

    def track(self, oid: str) -> np.ndarray:
        """The recorded positions (n, 3) m of object ``oid``."""
        with self._lock:
            return np.array([d[oid] for _, d in self.tracks if oid in d]).reshape(-1, 3)
