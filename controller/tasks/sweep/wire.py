"""The sweeping task's own Zenoh keys and their messages, between the simulator's rig and the orchestrator.

Both are std_msgs/String holding one JSON object, on the arm's keys (e.g. ``PSM1/sim/objects``).

``<arm>/sim/place_objects`` (a client asks; the simulator obeys on its next physics step)::

    {"seq": 7, "objects": {"crumb_0": {"position": [x, y], "yaw": 0.3}, "vase_1": {"position": [x, y]}}}

puts each named loose object (ids as on ``scene/obstacles``) at rest, standing on the table at
(x, y) m in ``PSM1_base``, turned by ``yaw`` rad (default 0) about z; and resets every loose
object's touch counters. ``seq`` (an integer) is echoed as ``placement`` in the report below. A
request that does not parse, names an unknown id or puts an object outside the table is dropped
whole and counted (``dropped.sim/place_objects`` in ``<arm>/sim/status``).

``<arm>/sim/objects`` (the simulator publishes at 10 Hz, with ``scene/obstacles``, and right after
a placement)::

    {"sim_time": 12.345, "placement": 7,
     "pan": {"lower": [x, y], "upper": [x, y], "floor_z": z},
     "objects": [{"id": "crumb_0", "class": "crumb", "position": [x, y, z], "yaw": 0.31,
                  "speed": 0.0, "in_pan": false, "touches": {"brush": 812, "pan": 40}}, ...]}

Positions m in ``PSM1_base``, speed m/s; ``in_pan``: the object's centre is over the pan's floor
and its bottom within ``IN_PAN_HEIGHT`` of it. ``touches`` counts, since the last placement, the
1 ms physics steps in which the object touched each other thing: ``arm`` (the PSM's links),
``brush``, ``pan``, ``wall`` or another obstacle's id; the table it stands on is not counted.

``sweep/obstacles`` (the orchestrator relays ``scene/obstacles``; ``wary sweep``'s controllers listen
here, ``wary run --obstacles-key sweep/obstacles``): each ``scene/obstacles`` message, its header
and stamp kept, without the crumbs the current stroke is not for (:data:`FOCUS_KEY`). Every object
of another class, the vase among them, passes unchanged; a stroke's focus holds until the next
stroke's is set, and everything passes between trials. A crumb's learned reward draws the brush
towards it, whichever crumb a stroke is for: a stroke that passes 20-32 mm beside another crumb
was drawn onto it and lost it about one time in three (the README's sweeping section).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from wary.sim.layout import TABLE_SIZE

#: The loose objects' poses, touches and whether they are in the dust pan (the simulator publishes).
SIM_OBJECTS = "sim/objects"
#: ``scene/obstacles`` as the controller of a stroke sees it (the orchestrator relays).
FOCUS_KEY = "sweep/obstacles"
#: The request that places loose objects (the simulator subscribes).
SIM_PLACE_OBJECTS = "sim/place_objects"


@dataclass(frozen=True)
class Placement:
    """One object of a ``place_objects`` request: obstacle ``index``, base-frame (x, y) m, ``yaw`` rad."""

    index: int
    xy: np.ndarray
    yaw: float


class PlacementError(ValueError):
    """A ``place_objects`` request that cannot be obeyed; the message says why."""


def parse_placement(text: str, ids: Mapping[str, int], loose: set[int]) -> tuple[int, list[Placement]]:
    """Parse a ``place_objects`` JSON request; returns (seq, placements). Raises :class:`PlacementError`.

    Parameters
    ----------
    text: the JSON text. ids: obstacle id -> index. loose: indices of the loose obstacles.
    """
    try:
        doc = json.loads(text)
    except ValueError as exc:
        raise PlacementError(f"not JSON: {exc}") from None
    if not isinstance(doc, dict) or set(doc) - {"seq", "objects"} or "objects" not in doc:
        raise PlacementError('expected {"seq": N, "objects": {ID: {"position": [x, y], "yaw": rad}}}')
    seq = doc.get("seq", 0)
    if not isinstance(seq, int) or isinstance(seq, bool):
        raise PlacementError(f"seq: expected an integer, got {seq!r}")
    objects = doc["objects"]
    if not isinstance(objects, dict):
        raise PlacementError("objects: expected a mapping from object id to {position, yaw}")
    half = TABLE_SIZE[0] / 2
    out = []
    for oid, spec in objects.items():
        if oid not in ids:
            raise PlacementError(f"objects.{oid}: no such obstacle (known: {', '.join(sorted(ids))})")
        if ids[oid] not in loose:
            raise PlacementError(f"objects.{oid}: a static obstacle cannot be placed")
        if not isinstance(spec, dict) or set(spec) - {"position", "yaw"} or "position" not in spec:
            raise PlacementError(f'objects.{oid}: expected {{"position": [x, y], "yaw": rad}}')
        pos = spec["position"]
        yaw = spec.get("yaw", 0.0)
        try:
            xy = np.array(pos, float).reshape(-1)
            yaw = float(yaw)
        except (TypeError, ValueError):
            raise PlacementError(f"objects.{oid}: position must be [x, y] and yaw a number") from None
        if xy.shape != (2,) or not np.all(np.isfinite(xy)) or not math.isfinite(yaw):
            raise PlacementError(f"objects.{oid}.position: expected two finite numbers [x, y] in metres")
        if np.any(np.abs(xy) > half):
            raise PlacementError(f"objects.{oid}.position: {xy.tolist()} is off the table (|x|, |y| <= {half} m)")
        out.append(Placement(ids[oid], xy, yaw))
    return seq, out


def focused(detections: tuple, focus_class: str, focus: str | None) -> tuple:
    """``detections`` (wary.controller.wire.codec.Detection) without the objects of ``focus_class``
    other than the one whose id is ``focus`` (None: all of them kept)."""
    if focus is None:
        return tuple(detections)
    return tuple(d for d in detections if d.class_id != focus_class or d.id == focus)

