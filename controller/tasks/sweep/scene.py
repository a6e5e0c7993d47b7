"""The sweeping task's part of a scene (``sweep:`` in a scene YAML): the brush, the dust pan, loose objects.

The paper's next application: the robot sweeps with a small brush from its start to a dust pan;
objects of class ``crumb`` (object A) must end in the pan, objects of class ``vase`` (object B)
must never be touched. A scene with a ``sweep`` section is planar (2-D); everything here is in its
plane coordinates (m) or in SI units, and everything has a default::

    sweep:
      table_below_plane: 0.020     # m: the tool tip moves this far above the table top
      brush: {depth: 0.010, width: 0.030}          # m: a bristle block below the tool tip
      pan: {mouth: [0.13, 0.0], depth: 0.05, width: 0.06}
      objects:                     # classes whose objects are loose bodies (default: crumb, vase)
        crumb: {shape: box, size: [0.010, 0.010, 0.008], mass: 0.0015, friction: 0.35}
        vase: {shape: cylinder, radius: 0.010, height: 0.030, mass: 0.030, friction: 0.5}

**Brush.** A rigid bristle block, ``depth`` along the sweep (x) by ``width`` across it (y), hanging
from the tool tip down to ``press`` below the table top: its bristles touch the table through a
soft contact (``stiffness``, ``damping``: bristles are compliant). Its long side stays along y (the
wrist keeps the brush level and square to the sweep). Its face is trimmed to a shallow V
(``v_angle`` rad from the y axis, each half; 0 is a flat face), the middle set back: a crumb it
pushes settles in the middle instead of wandering along the face while the brush swerves.

**Pan.** An open box lying on the table: a floor flush with the table top (a dust pan's lip lies
flat on the floor, so an object slides in without a step) and walls at the back and both sides;
the mouth faces -x (the sweep enters along +x). ``mouth`` is the middle of its open front edge;
``depth`` and ``width`` are inner sizes.

**Loose objects.** Obstacles whose class is in ``objects`` are free bodies resting on the table
(their scene position is where they stand); everything else in the scene stays static. Friction
coefficients are against the table: PyBullet multiplies the two bodies' coefficients and the table
and the pan are 1.0; the brush's coefficient multiplies the object's (1.0 x 0.35 = 0.35 for a crumb
against the bristles, less than tan(v_angle) = 0.57, so a crumb on one half of the V slides to the
middle).
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from wary.controller.formats.sections import SceneSection

#: The class of object A (swept into the pan) and of object B (never touched).
CRUMB = "crumb"
VASE = "vase"
IN_PAN_HEIGHT = 0.003  # m: an object's bottom this close to the pan floor counts as in the pan


class BrushSpec(BaseModel):
    """The bristle block held by the tool: sizes m, V angle rad, mass kg, contact stiffness N/m, damping N s/m."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    depth: float = Field(0.010, gt=0, le=0.05)
    width: float = Field(0.030, gt=0, le=0.10)
    v_angle: float = Field(0.52, ge=0, le=0.8)
    press: float = Field(0.0003, ge=0, le=0.003)
    mass: float = Field(0.005, gt=0)
    friction: float = Field(1.0, ge=0)
    stiffness: float = Field(300.0, gt=0)
    damping: float = Field(5.0, ge=0)


def brush_extent(brush: BrushSpec) -> tuple[np.ndarray, np.ndarray]:
    """The brush's footprint about the tool tip: (lower (2,), upper (2,)) m, its V face's ends included."""
    ahead = brush.depth / 2 + brush.width / 2 * np.tan(brush.v_angle)
    return np.array([-brush.depth / 2, -brush.width / 2]), np.array([ahead, brush.width / 2])


class PanSpec(BaseModel):
    """The dust pan: ``mouth`` (2,) m in plane coordinates; inner ``depth`` (x) and ``width`` (y), walls, m."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    mouth: tuple[float, float] = (0.13, 0.0)
    depth: float = Field(0.05, gt=0)
    width: float = Field(0.06, gt=0)
    wall_height: float = Field(0.015, gt=0)
    wall_thickness: float = Field(0.002, gt=0)
    friction: float = Field(1.0, ge=0)

    def inner(self) -> tuple[np.ndarray, np.ndarray]:
        """The floor's inner rectangle in plane coordinates: lower and upper corners (2,), m."""
        m = np.asarray(self.mouth, float)
        return m + np.array([0.0, -self.width / 2]), m + np.array([self.depth, self.width / 2])

    def walls(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """The walls' footprints in plane coordinates: (lower (2,), upper (2,)) m each (two sides, the back)."""
        lo, hi = self.inner()
        t = self.wall_thickness
        return [(np.array([lo[0], hi[1]]), np.array([hi[0] + t, hi[1] + t])),
                (np.array([lo[0], lo[1] - t]), np.array([hi[0] + t, lo[1]])),
                (np.array([hi[0], lo[1] - t]), np.array([hi[0] + t, hi[1] + t]))]

    def contains(self, point: np.ndarray) -> bool:
        """Whether a plane point (2,) m lies over the pan's floor (inside the walls, past the mouth)."""
        lo, hi = self.inner()
        p = np.asarray(point, float)[:2]
        return bool(np.all(p >= lo) and np.all(p <= hi))


class BoxObject(BaseModel):
    """A loose box: full ``size`` (x, y, z) m, ``mass`` kg, ``friction`` against the table."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    shape: Literal["box"]
    size: tuple[float, float, float] = Field(...)
    mass: float = Field(gt=0)
    friction: float = Field(0.5, ge=0)

    @property
    def height(self) -> float:
        return float(self.size[2])

    @property
    def extents(self) -> np.ndarray:
        return np.array(self.size, float)


class CylinderObject(BaseModel):
    """A loose upright cylinder: ``radius`` and ``height`` m, ``mass`` kg, ``friction`` against the table."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    shape: Literal["cylinder"]
    radius: float = Field(gt=0)
    height: float = Field(gt=0)
    mass: float = Field(gt=0)
    friction: float = Field(0.5, ge=0)

    @property
    def extents(self) -> np.ndarray:
        return np.array([2 * self.radius, 2 * self.radius, self.height], float)


LooseObject = Annotated[BoxObject | CylinderObject, Field(discriminator="shape")]


def push_standoff(brush: BrushSpec, half_size: float) -> float:
    """Where a square object of half-size ``half_size`` (m) sits in the brush's V: its centre's distance (m) ahead
    of the tool tip, on the brush's middle line.

    The V's faces run from the block's face (``depth / 2`` ahead of the tip) forward by ``|y| tan(v_angle)``
    at ``y`` across; the object's back corners (at ``+-half_size`` across) rest on them, so its back is
    ``depth / 2 + half_size tan(v_angle)`` ahead and its centre ``half_size`` further. The ``crumb``
    class's ``standoff`` is this value for the shipped brush and crumb (5 + 2.9 + 5 = 12.9 mm, 13 mm).
    """
    return float(brush.depth / 2 + half_size * np.tan(brush.v_angle) + half_size)


def carry_heading(brush: BrushSpec, obj: BoxObject | CylinderObject) -> float:
    """The steepest heading (rad from the brush's +x) at which the brush's V carries ``obj`` instead of losing it.

    The brush's long side stays along y, so a push at heading ``h`` meets the object with one half of
    the V, whose face normal is ``v_angle`` off x. Up to ``v_angle`` the object is held between both
    halves; beyond, on one half, it stays put on the face while the push lies inside that face's
    friction cone, ``atan(mu)`` wide, ``mu`` the brush's and the object's coefficients multiplied (as
    PyBullet does); steeper, it slides along the face to the brush's end and off. For the shipped
    brush and crumb: 0.52 rad + atan(1.0 x 0.35) = 0.86 rad, 49.1 degrees.
    """
    return float(brush.v_angle + np.arctan(brush.friction * obj.friction))


def default_objects() -> dict[str, BoxObject | CylinderObject]:
    """A 10 x 10 x 8 mm plastic crumb of 1.5 g and a 2 cm wide, 3 cm tall vase of 30 g."""
    return {
        CRUMB: BoxObject(shape="box", size=(0.010, 0.010, 0.008), mass=0.0015, friction=0.35),
        VASE: CylinderObject(shape="cylinder", radius=0.010, height=0.030, mass=0.030, friction=0.5),
    }


class SweepSetup(BaseModel):
    """The ``sweep`` section of a scene (see the module docstring)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    table_below_plane: float = Field(0.020, gt=0, le=0.05)
    table_friction: float = Field(1.0, ge=0)
    brush: BrushSpec = BrushSpec()
    pan: PanSpec = PanSpec()
    objects: dict[str, LooseObject] = Field(default_factory=default_objects)

    def object_for(self, class_name: str) -> BoxObject | CylinderObject | None:
        """The loose-object description of a class, or None for a static obstacle."""
        return self.objects.get(class_name)


#: The scene key of the sweeping task.
SWEEP = "sweep"


def _planar(scene, setup: SweepSetup) -> None:
    if scene.dim != 2:
        raise ValueError(f"sweep: the sweeping task is planar, but start has {scene.dim} coordinates")


#: The ``sweep:`` scene section (entry point ``wary.scene_sections``: ``sweep``).
SECTION = SceneSection(SWEEP, SweepSetup, _planar)


def sweep_setup(scene) -> SweepSetup | None:
    """A scene's ``sweep`` section, or None if it is not a sweeping-task scene."""
    return None if scene is None else scene.section(SWEEP)
