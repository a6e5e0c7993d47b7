"""The sweeping task's scene in ``PSM1_base`` (pure numpy; PyBullet builds it in :mod:`.rig`).

A scene with a ``sweep`` section (:mod:`wary.controller.tasks.sweep.scene`) is laid out as:

* the table, its top ``sweep.table_below_plane`` below the tool's plane;
* the brush, a box hanging from the tool tip to ``brush.press`` below the table top
  (:class:`BrushBody`, the layout's ``extra``);
* the dust pan: a 1 mm floor plate whose top is flush with the table top, and three walls (back,
  left, right) standing on it, the mouth open towards -x (the layout's ``fixtures``, named ``pan``);
* each obstacle whose class is in ``sweep.objects`` as a loose body standing on the table at its
  scene position (x, y), with its shape, mass and friction; other obstacles as in any scene.

The messages of the simulator's sweep keys are in :mod:`wary.controller.tasks.sweep.wire`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from wary.controller.formats.plane import to_base
from wary.controller.formats.scene import Scene
from wary.controller.tasks.sweep.scene import IN_PAN_HEIGHT, SWEEP, BoxObject, PanSpec, SweepSetup, sweep_setup
from wary.sim.layout import (
    Box,
    BoxBody,
    Cylinder,
    GeometryHook,
    PlacedObstacle,
    SceneLayout,
    table_body,
    wall_bodies,
)

V_PLATE = 0.002  # m, thickness of the plates that make a brush's V face


@dataclass(frozen=True)
class BrushBody:
    """A brush held by the tool, its centre ``offset`` (3,) m from the tool tip in ``PSM1_base`` axes
    (it stays level): ``extents`` (3,) m (depth x, width y, height z); its face a V of ``v_angle``
    rad per half (two boxes, the middle set back; 0: one box); ``mass`` kg, lateral ``friction``,
    soft-contact ``stiffness`` N/m and ``damping`` N s/m (compliant bristles)."""

    extents: np.ndarray
    offset: np.ndarray
    mass: float
    friction: float
    stiffness: float
    damping: float
    v_angle: float = 0.0

    def parts(self) -> list[tuple[np.ndarray, np.ndarray, float]]:
        """The boxes making the brush: (centre (3,) m in the brush frame, full extents (3,) m, yaw rad).

        The block itself (``depth`` x ``width``), and with a V two plates ``V_PLATE`` thick in front
        of it whose front faces run from the middle of the block's face (x = depth/2, y = 0) to its
        ends, ``width/2 tan(v_angle)`` further forward.
        """
        d, w, h = (float(v) for v in self.extents)
        a = float(self.v_angle)
        out = [(np.zeros(3), np.array([d, w, h]), 0.0)]
        if a <= 0:
            return out
        length = (w / 2) / math.cos(a)
        for side in (1.0, -1.0):
            mid = np.array([d / 2 + (w / 4) * math.tan(a), side * w / 4])  # middle of this half's front face
            normal = np.array([math.cos(a), -side * math.sin(a)])  # its outward (forward) normal
            c = mid - normal * V_PLATE / 2
            out.append((np.array([c[0], c[1], 0.0]), np.array([V_PLATE, length, h]), -side * a))
        return out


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
    """Lay out a scene with a ``sweep`` section (see the module docstring); ``plane_origin`` (3,) m."""
    setup = sweep_setup(scene)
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
        pan_bodies(setup.pan, plane_origin, top),
        rig=SWEEP,
        extra=brush_body(setup),
    )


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


