"""The sweeping task's scene in ``PSM1_base`` (pure numpy; PyBullet builds it in :mod:`.sweep_rig`).

A scene with a ``sweep`` section (:mod:`wary.controller.tasks.sweep.scene`) is laid out as:

* the table, its top ``sweep.table_below_plane`` below the tool's plane;
* the brush, a box hanging from the tool tip to ``brush.press`` below the table top;
* the dust pan: a 1 mm floor plate whose top is flush with the table top, and three walls (back,
  left, right) standing on it, the mouth open towards -x;
* each obstacle whose class is in ``sweep.objects`` as a loose body standing on the table at its
  scene position (x, y), with its shape, mass and friction; other obstacles as in any scene.

Wire formats of the simulator's sweep keys (std_msgs/String holding one JSON object):

``<arm>/sim/place_objects`` (a client asks; the simulator obeys on its next physics step)::

    {"seq": 7, "objects": {"crumb_0": {"position": [x, y], "yaw": 0.3}, "vase_1": {"position": [x, y]}}}

puts each named loose object (ids as on ``scene/obstacles``) at rest, standing on the table at
(x, y) m in ``PSM1_base``, turned by ``yaw`` rad (default 0) about z; and resets every loose
object's touch counters. ``seq`` (an integer) is echoed as ``placement`` in the report below. A
request that does not parse, names an unknown id or puts an object outside the table is dropped
whole and counted (``dropped.place_objects`` in ``<arm>/sim/status``).

``<arm>/sim/objects`` (the simulator publishes at 10 Hz and right after a placement)::

    {"sim_time": 12.345, "placement": 7,
     "pan": {"lower": [x, y], "upper": [x, y], "floor_z": z},
     "objects": [{"id": "crumb_0", "class": "crumb", "position": [x, y, z], "yaw": 0.31,
                  "speed": 0.0, "in_pan": false, "touches": {"brush": 812, "pan": 40}}, ...]}

Positions m in ``PSM1_base``, speed m/s; ``in_pan``: the object's centre is over the pan's floor
and its bottom within ``IN_PAN_HEIGHT`` of it. ``touches`` counts, since the last placement, the
1 ms physics steps in which the object touched each other thing: ``arm`` (the PSM's links),
``brush``, ``pan``, ``wall`` or another obstacle's id; the table it stands on is not counted.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from wary.controller.formats.plane import to_base
from wary.controller.formats.scene import Scene
from wary.controller.tasks.sweep.scene import IN_PAN_HEIGHT, BoxObject, PanSpec, SweepSetup
from wary.sim.layout import (
    TABLE_SIZE,
    Box,
    BoxBody,
    BrushBody,
    Cylinder,
    GeometryHook,
    PlacedObstacle,
    SceneLayout,
    table_body,
    wall_bodies,
)

PAN_FLOOR_THICKNESS = 0.001  # m
PAN = "pan"


def brush_body(setup: SweepSetup) -> BrushBody:
    """The brush: from the tool tip down to ``press`` below the table top, centred under the tip."""
    b = setup.brush
    height = setup.table_below_plane + b.press
    return BrushBody(np.array([b.depth, b.width, height]), np.array([0.0, 0.0, -height / 2]), b.mass,
                     b.friction, b.stiffness, b.damping, b.v_angle)


def pan_bodies(pan: PanSpec, plane_origin: np.ndarray, table_top: float) -> tuple[BoxBody, ...]:
    """The pan's floor (top flush with the table top) and its back, left and right walls, in ``PSM1_base``."""
    lo, hi = (to_base(c, plane_origin)[0][:2] for c in pan.inner())
    cx, cy = (lo + hi) / 2
    th, h = pan.wall_thickness, pan.wall_height
    zf = table_top - PAN_FLOOR_THICKNESS / 2
    zw = table_top + h / 2
    mu = pan.friction
    return (
        BoxBody(np.array([(lo[0] + hi[0] + th) / 2, cy, zf]),
                np.array([pan.depth + th, pan.width + 2 * th, PAN_FLOOR_THICKNESS]), friction=mu, name=PAN),
        BoxBody(np.array([hi[0] + th / 2, cy, zw]), np.array([th, pan.width + 2 * th, h]), friction=mu, name=PAN),
        BoxBody(np.array([cx, hi[1] + th / 2, zw]), np.array([pan.depth, th, h]), friction=mu, name=PAN),
        BoxBody(np.array([cx, lo[1] - th / 2, zw]), np.array([pan.depth, th, h]), friction=mu, name=PAN),
    )


def table_top_of(setup: SweepSetup, plane_origin: np.ndarray) -> float:
    """Height (m, ``PSM1_base``) of the sweep table's top."""
    return float(plane_origin[2]) - setup.table_below_plane


def loose_geometry(obj) -> Box | Cylinder:
    """The simulator's shape of a loose object."""
    if isinstance(obj, BoxObject):
        return Box(tuple(float(v) for v in obj.size))
    return Cylinder(float(obj.radius), float(obj.height))


def sweep_layout(scene: Scene, plane_origin: np.ndarray, geometry_for: GeometryHook) -> SceneLayout:
    """Lay out a scene with a ``sweep`` section (see the module docstring)."""
    setup = scene.sweep
    assert setup is not None
    top = table_top_of(setup, plane_origin)
    obstacles = []
    for ob in scene.obstacles:
        pos = to_base(np.array(ob.position), plane_origin)[0]
        obj = setup.object_for(ob.class_name)
        if obj is None:
            geom = geometry_for(ob)
            obstacles.append(PlacedObstacle(ob.class_name, pos, geom.size, geom))
            continue
        geom = loose_geometry(obj)
        pos[2] = top + obj.height / 2
        obstacles.append(PlacedObstacle(ob.class_name, pos, geom.size, geom, float(obj.mass), float(obj.friction)))
    return SceneLayout(
        2,
        plane_origin,
        table_body(plane_origin, setup.table_below_plane, setup.table_friction),
        wall_bodies(scene.walls, plane_origin),
        tuple(obstacles),
        to_base(np.array(scene.start), plane_origin)[0],
        to_base(np.array(scene.goal), plane_origin)[0],
        brush_body(setup),
        pan_bodies(setup.pan, plane_origin, top),
    )


def obstacle_id(class_name: str, index: int) -> str:
    """The id of obstacle ``index`` on ``scene/obstacles`` and in the sweep reports."""
    return f"{class_name}_{index}"


def pan_region(layout: SceneLayout) -> tuple[np.ndarray, np.ndarray, float] | None:
    """The pan floor's inner rectangle in ``PSM1_base``: lower, upper (2,) m and floor height m; None: no pan."""
    pan = [b for b in layout.fixtures if b.name == PAN]
    if not pan:
        return None
    floor, back, left, right = pan[:4]
    lo = np.array([floor.center[0] - floor.extents[0] / 2, right.center[1] + right.extents[1] / 2])
    hi = np.array([back.center[0] - back.extents[0] / 2, left.center[1] - left.extents[1] / 2])
    return lo, hi, float(floor.center[2] + floor.extents[2] / 2)


def in_pan(position: np.ndarray, bottom: float, region: tuple[np.ndarray, np.ndarray, float] | None) -> bool:
    """Whether an object centred at ``position`` (3,) m with its lowest point at ``bottom`` m is in the pan."""
    if region is None:
        return False
    lo, hi, floor = region
    p = np.asarray(position, float)
    return bool(np.all(p[:2] >= lo) and np.all(p[:2] <= hi) and bottom - floor <= IN_PAN_HEIGHT)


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
