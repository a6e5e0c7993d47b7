"""The sweeping task's Zenoh endpoints on the simulator: ``<arm>/sim/objects`` and ``<arm>/sim/place_objects``.

The node extension (:class:`wary.sim.rigs.NodeExtension`) of a sweep scene with loose objects: it
publishes the rig's report (:meth:`.rig.SweepRig.report`) on ``<arm>/sim/objects`` with every
``scene/obstacles`` (10 Hz) and right after a placement, and obeys ``<arm>/sim/place_objects``
(messages in :mod:`wary.controller.tasks.sweep.wire`). The subscriber only decodes and queues; a
request that does not parse is dropped whole and counted; the loop places the objects before its
next physics steps.
"""

from __future__ import annotations

import collections
import json
import logging
import threading

from wary.controller.tasks.sweep.wire import SIM_OBJECTS, SIM_PLACE_OBJECTS, Placement, PlacementError, parse_placement
from wary.controller.wire import codec
from wary.controller.wire.errors import DecodeError
from wary.sim.rigs import NodeExtension, RigContext

log = logging.getLogger("wary.sim")


class SweepNode(NodeExtension):
    """``sim/objects`` and ``sim/place_objects`` of a sweep scene; ``context``: the node's (:mod:`wary.sim.rigs`)."""

    def __init__(self, context: RigContext):
        self.ctx = context
        self.rig = context.world.rig
        self._lock = threading.Lock()
        self._placements: collections.deque[tuple[int, list[Placement]]] = collections.deque()
        self._objects = None

    def _loose(self) -> list[int]:
        return self.rig.loose if self.rig is not None else []

    def open(self) -> None:
        if self._loose():
            self._objects = self.ctx.declare_publisher(SIM_OBJECTS)
            self.ctx.declare_subscriber(SIM_PLACE_OBJECTS, self._on_place_objects)

    def _on_place_objects(self, sample) -> None:
        topic = SIM_PLACE_OBJECTS
        self.ctx.received(topic)
        try:
            text = codec.decode_string(sample.payload.to_bytes())
            ids = {self.ctx.obstacle_id(i): i for i in range(len(self.ctx.layout.obstacles))}
            request = parse_placement(text, ids, set(self._loose()))
        except (DecodeError, PlacementError) as exc:
            self.ctx.drop(topic, str(exc))
            return
        with self._lock:
            self._placements.append(request)

    def apply(self) -> bool:
        with self._lock:
            placements = list(self._placements)
            self._placements.clear()
        for seq, items in placements:
            self.rig.place(seq, items)
            log.info("placed %d object(s) (request %d)", len(items), seq)
        return bool(placements)

    def publish(self) -> None:
        if self._objects is not None:
            report = self.rig.report(self.ctx.sim_time())
            self._objects.put(codec.encode_string(json.dumps(report)))
