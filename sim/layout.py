"""Where a scene's parts sit in the arm's base frame (pure numpy; PyBullet builds them in world.py).

A scene (``controller/formats/scene.py``) is 2-D or 3-D. The simulator is always 3-D and its world frame
is ``PSM1_base`` (origin at the RCM, the shaft pointing along -z at q = 0). A planar scene lies
in the plane through ``plane_origin`` spanned by the base frame's x and y axes (see
``controller/formats/plane.py``): the 2-D point ``(x, y)`` is the 3-D point ``plane_origin + (x, y, 0)``,
by default ``(-0.05, -0.05, -0.15)`` m, 15 cm below the RCM, so that the 2-D square
``[-0.05, 0.15]^2`` m is inside the PSM's reach (at most 0.21 m from the RCM). 3-D scenes are
already in ``PSM1_base``; their walls (2-D polylines) are placed with ``plane_origin`` the same
way.

The table top lies ``TABLE_BELOW_PLANE`` below the plane; walls stand on the table, thin boxes
along each polyline segment. Obstacles are bodies centred at their position, turned by their
orientation (a scene's ``orientation`` or ``yaw``); their shape comes from a geometry hook
(``geometry_for``), by default a sphere (see :func:`default_obstacle_geometry`).

A scene with a section that has a simulator rig (:mod:`wary.sim.rigs`) is laid out by the rig's
layout hook instead: it may add static ``fixtures``, loose obstacles (``mass`` > 0) and its own
description in ``extra``, and the layout names the rig (``rig``) for the world to build it.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from wary.controller.base.errors import InputError
from wary.controller.formats.plane import DEFAULT_PLANE_ORIGIN, plane_origin_of, to_base, to_plane
from wary.controller.formats.scene import ObstacleSpec, Scene
from wary.sim.rigs import RIGS, SimRig

__all__ = [
    "DEFAULT_PLANE_ORIGIN",
    "Box",
    "BoxBody",
    "Capsule",
    "Cylinder",
    "Geometry",
    "GeometryHook",
    "Mesh",
    "PlacedObstacle",
    "SceneLayout",
    "Sphere",
    "default_obstacle_geometry",
    "layout_scene",
    "obstacle_id",
    "place_obstacles",
    "plain_layout",
    "plane_origin_of",
    "table_body",
    "to_base",
    "to_plane",
    "wall_bodies",
]

TABLE_BELOW_PLANE = 0.010  # m, table top below the scene plane
TABLE_SIZE = (0.50, 0.50, 0.02)  # m, full extents
WALL_HEIGHT = 0.020  # m, above the table top
WALL_THICKNESS = 0.003  # m
DEFAULT_OBSTACLE_RADIUS = 0.005  # m, a 1 cm marker when nothing else is known


@dataclass(frozen=True)
class Sphere:
    """A sphere of ``radius`` m."""

    radius: float

    @property
    def size(self) -> np.ndarray:
        return np.full(3, 2.0 * self.radius)


@dataclass(frozen=True)
class Box:
    """An axis-aligned box of full ``extents`` (3,) m."""

    extents: tuple[float, float, float]

    @property
    def size(self) -> np.ndarray:
        return np.array(self.extents, dtype=float)


@dataclass(frozen=True)
class Cylinder:
    """A cylinder along z: ``radius`` and full ``length``, m."""

    radius: float
    length: float

    @property
    def size(self) -> np.ndarray:
        return np.array([2 * self.radius, 2 * self.radius, self.length])


@dataclass(frozen=True)
class Capsule:
    """A capsule along z: ``radius`` and cylinder ``length`` (caps excluded), m."""

    radius: float
    length: float

    @property
    def size(self) -> np.ndarray:
        return np.array([2 * self.radius, 2 * self.radius, self.length + 2 * self.radius])


@dataclass(frozen=True)
class Mesh:
    """A mesh file (anything PyBullet reads, e.g. OBJ) scaled by ``scale``; ``extents`` (3,) m."""

    path: Path
    extents: tuple[float, float, float]
    scale: float = 1.0

    @property
    def size(self) -> np.ndarray:
        return np.array(self.extents, dtype=float) * self.scale


Geometry = Sphere | Box | Cylinder | Capsule | Mesh
#: Hook from an obstacle (class name, position, optional size) to its shape.
GeometryHook = Callable[[ObstacleSpec], Geometry]


def default_obstacle_geometry(obstacle: ObstacleSpec) -> Geometry:
    """A sphere: diameter = the largest extent of ``obstacle.size``, else a 1 cm marker.

    An obstacle class with its own geometry (obstacle-class YAML, another part of the project)
    plugs in by passing another :data:`GeometryHook` to :func:`layout_scene`.
    """
    if obstacle.size is not None and max(obstacle.size) > 0:
        return Sphere(max(obstacle.size) / 2.0)
    return Sphere(DEFAULT_OBSTACLE_RADIUS)


@dataclass(frozen=True)
class BoxBody:
    """A static box: ``center`` (3,) m, full ``extents`` (3,) m, rotated by ``yaw`` rad about z.

    ``friction`` is its lateral friction coefficient (None: PyBullet's default); ``name`` says what
    it is in contact reports (e.g. ``"pan"``).
    """

    center: np.ndarray
    extents: np.ndarray
    yaw: float = 0.0
    friction: float | None = None
    name: str = ""


@dataclass(frozen=True)
class PlacedObstacle:
    """An obstacle in ``PSM1_base``: ``position`` (3,) m, bounding-box ``size`` (3,) m, shape.

    ``mass`` > 0 (kg) makes it a loose body that rests on the table and can be pushed, with lateral
    ``friction``; 0 is a static obstacle. ``orientation`` (4,) is the body's orientation in
    ``PSM1_base``, a unit quaternion ``[x, y, z, w]`` (the scene's ``orientation`` or ``yaw``); the
    geometry and ``size`` are in the body's own axes.
    """

    class_name: str
    position: np.ndarray
    size: np.ndarray
    geometry: Geometry
    mass: float = 0.0
    friction: float | None = None
    orientation: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))


@dataclass(frozen=True)
class SceneLayout:
    """Everything the world builds, in ``PSM1_base`` (m). ``dim`` is the scene's dimension.

    ``fixtures`` are further static boxes (named, e.g. for contact reports); ``rig`` names the
    simulator rig (:mod:`wary.sim.rigs`) that the world builds for this scene, None for none;
    ``extra`` is that rig's own description of its bodies (picklable: a ``--gui`` window builds
    its copy of the world from the layout in another process).
    """

    dim: int
    plane_origin: np.ndarray
    table: BoxBody
    walls: tuple[BoxBody, ...] = ()
    obstacles: tuple[PlacedObstacle, ...] = ()
    start: np.ndarray | None = None
    goal: np.ndarray | None = None
    fixtures: tuple[BoxBody, ...] = ()
    rig: str | None = None
    extra: object = None


def table_body(plane_origin: np.ndarray, below: float = TABLE_BELOW_PLANE,
               friction: float | None = None) -> BoxBody:
    """The table: its top ``below`` m (default ``TABLE_BELOW_PLANE``) below the plane, centred under the RCM."""
    ext = np.array(TABLE_SIZE)
    top = float(plane_origin[2]) - below
    return BoxBody(np.array([0.0, 0.0, top - ext[2] / 2]), ext, friction=friction, name="table")


def wall_bodies(
    walls: Sequence[Sequence[Sequence[float]]], plane_origin: np.ndarray
) -> tuple[BoxBody, ...]:
    """Thin boxes standing on the table along every segment of every 2-D polyline (m)."""
    top = float(plane_origin[2]) - TABLE_BELOW_PLANE
    out = []
    for line in walls:
        pts = np.asarray(line, dtype=float).reshape(-1, 2)
        for a, b in itertools.pairwise(pts):
            d = b - a
            length = float(np.hypot(d[0], d[1]))
            if length < 1e-9:
                continue
            mid = (a + b) / 2 + plane_origin[:2]
            center = np.array([mid[0], mid[1], top + WALL_HEIGHT / 2])
            out.append(
                BoxBody(
                    center, np.array([length, WALL_THICKNESS, WALL_HEIGHT]), math.atan2(d[1], d[0])
                )
            )
    return tuple(out)


def place_obstacles(
    obstacles: Sequence[ObstacleSpec],
    plane_origin: np.ndarray,
    geometry_for: GeometryHook = default_obstacle_geometry,
) -> tuple[PlacedObstacle, ...]:
    """Obstacles in ``PSM1_base``: 2-D positions go onto the scene plane."""
    out = []
    for ob in obstacles:
        pos = to_base(np.array(ob.position), plane_origin)[0]
        geom = geometry_for(ob)
        out.append(PlacedObstacle(ob.class_name, pos, geom.size, geom, orientation=ob.quaternion))
    return tuple(out)


def obstacle_id(class_name: str, index: int) -> str:
    """The detection id of obstacle ``index`` on ``scene/obstacles`` (and in contact counts)."""
    return f"{class_name}_{index}"


def plain_layout(scene: Scene, origin: np.ndarray, geometry_for: GeometryHook = default_obstacle_geometry
                 ) -> SceneLayout:
    """A scene's table, walls, static obstacles, start and goal in ``PSM1_base``; ``origin`` (3,) m."""
    return SceneLayout(
        scene.dim,
        origin,
        table_body(origin),
        wall_bodies(scene.walls, origin),
        place_obstacles(scene.obstacles, origin, geometry_for),
        to_base(np.array(scene.start), origin)[0],
        to_base(np.array(scene.goal), origin)[0],
    )


def rig_for(scene: Scene) -> SimRig | None:
    """The simulator rig of the scene's sections (:mod:`wary.sim.rigs`), or None; at most one may have one."""
    rigs = [r for r in (RIGS.find(name) for name in scene.sections) if r is not None]
    if len(rigs) > 1:
        names = ", ".join(r.name for r in rigs)
        raise InputError(f"the scene's sections {names} each have a simulator rig; a scene can use only one",
                         field=rigs[1].name)
    return rigs[0] if rigs else None


def layout_scene(
    scene: Scene | None,
    *,
    plane_origin: Sequence[float] | None = None,
    geometry_for: GeometryHook = default_obstacle_geometry,
) -> SceneLayout:
    """Place a scene's table, walls, obstacles, start and goal in ``PSM1_base``.

    Parameters
    ----------
    scene: the scene, or None for an empty table.
    plane_origin: (3,) m, overrides the scene's ``plane_origin``.
    geometry_for: the obstacle-shape hook.
    """
    origin = plane_origin_of(scene, plane_origin)
    if scene is None:
        return SceneLayout(3, origin, table_body(origin))
    rig = rig_for(scene)
    if rig is None:
        return plain_layout(scene, origin, geometry_for)
    layout = rig.layout(scene, origin, geometry_for)
    return layout if layout.rig is not None else replace(layout, rig=rig.name)
