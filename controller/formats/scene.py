"""Scenes: obstacles (class name + position), start, goal and timing, as read from scene YAML.

A scene YAML may also hold a task's own top-level keys, the scene sections of
:mod:`wary.controller.formats.sections`; :meth:`Scene.section` returns one.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator
from pydantic_core import InitErrorDetails, PydanticCustomError
from wary.controller.base.errors import InputError
from wary.controller.base.validation import load_model
from wary.controller.formats.sections import SCENE_KEYS, SECTIONS

#: how far from 1 a scene's quaternion's norm may be (rounded YAML values); it is then normalised
UNIT_TOLERANCE = 1e-3


class ObstacleSpec(BaseModel):
    """One obstacle in a scene or a demonstration.

    ``class`` is any name; ``position`` is in metres, same dimension as the trajectory.
    ``size`` (optional, metres) is the detected bounding-box extent, used by classes whose
    geometry scales with the detection.

    The object's orientation in the arm base frame (``PSM1_base``; for a planar scene, the plane's
    axes, which are the base frame's) is either ``orientation``, a quaternion ``[x, y, z, w]``
    (finite, of norm 1 within :data:`UNIT_TOLERANCE`; it is normalised), or ``yaw``, degrees about
    z; at most one of them. Neither: the object's axes are the base frame's. The class geometry
    (a box's extents, a cylinder's axis) is placed in the object's own axes.
    """

    model_config = ConfigDict(extra="forbid", populate_by_name=True, frozen=True)

    class_name: str = Field(alias="class", min_length=1)
    position: tuple[float, ...]
    size: tuple[float, ...] | None = None
    orientation: tuple[float, float, float, float] | None = None
    yaw: float | None = None

    @field_validator("orientation")
    @classmethod
    def _unit_quaternion(cls, v: tuple[float, ...] | None) -> tuple[float, ...] | None:
        if v is None:
            return v
        q = np.asarray(v, float)
        if not np.all(np.isfinite(q)):
            raise ValueError("expected a finite quaternion [x, y, z, w]")
        norm = float(np.linalg.norm(q))
        if abs(norm - 1.0) > UNIT_TOLERANCE:
            raise ValueError(f"expected a unit quaternion [x, y, z, w], got norm {norm:.6g}")
        return tuple(float(c) for c in q / norm)

    @field_validator("yaw")
    @classmethod
    def _finite_yaw(cls, v: float | None) -> float | None:
        if v is not None and not np.isfinite(v):
            raise ValueError("expected a finite angle in degrees")
        return v

    @model_validator(mode="after")
    def _one_orientation(self) -> ObstacleSpec:
        if self.orientation is not None and self.yaw is not None:
            raise ValueError("give either orientation (a quaternion) or yaw (degrees), not both")
        return self

    @property
    def quaternion(self) -> np.ndarray:
        """(4,) the object's orientation as a unit quaternion ``[x, y, z, w]`` (identity when none is given)."""
        if self.orientation is not None:
            return np.array(self.orientation, float)
        if self.yaw is not None:
            half = np.radians(self.yaw) / 2.0
            return np.array([0.0, 0.0, np.sin(half), np.cos(half)])
        return np.array([0.0, 0.0, 0.0, 1.0])

    @property
    def oriented(self) -> bool:
        """True when the scene gives an orientation (even the identity)."""
        return self.orientation is not None or self.yaw is not None

    @field_validator("position")
    @classmethod
    def _position_dim(cls, v: tuple[float, ...]) -> tuple[float, ...]:
        if len(v) not in (2, 3):
            raise ValueError(f"expected 2 or 3 coordinates, got {len(v)}")
        if not all(np.isfinite(v)):
            raise ValueError("expected finite coordinates")
        return v

    @field_validator("size")
    @classmethod
    def _size_positive(cls, v: tuple[float, ...] | None) -> tuple[float, ...] | None:
        if v is not None and (len(v) != 3 or not all(np.isfinite(v)) or min(v) < 0):
            raise ValueError("expected three finite non-negative extents [sx, sy, sz] in metres")
        return v

    @property
    def dim(self) -> int:
        return len(self.position)

    def as_yaml(self) -> dict:
        out: dict = {"class": self.class_name, "position": [float(p) for p in self.position]}
        if self.size is not None:
            out["size"] = [float(s) for s in self.size]
        if self.orientation is not None:
            out["orientation"] = [float(c) for c in self.orientation]
        if self.yaw is not None:
            out["yaw"] = float(self.yaw)
        return out


class Scene(BaseModel):
    """A planning problem: where to start, where to go, and what is in the way.

    ``duration`` (s) defaults to the learned skill's demonstrated duration; ``dt`` (s) to the
    controller's step. ``walls`` are polylines drawn in plots and built as bodies by the simulator;
    ``plane_origin`` places a planar (2-D) scene in the arm's 3-D base frame. Any other key is a
    registered scene section (:mod:`wary.controller.formats.sections`), validated by its model and
    kept as pydantic's extra fields (``scene.section(name)``, or ``scene.<name>`` when present);
    an unregistered key is an "unknown key" error.
    """

    # "allow" only so that the validated sections can be kept as extras: _with_sections admits no
    # key that is neither a field nor a registered section.
    model_config = ConfigDict(extra="allow", frozen=True)

    start: tuple[float, ...]
    goal: tuple[float, ...]
    obstacles: tuple[ObstacleSpec, ...] = ()
    duration: float | None = Field(default=None, gt=0)
    dt: float | None = Field(default=None, gt=0)
    frame: str | None = None
    walls: tuple[tuple[tuple[float, float], ...], ...] = ()
    plane_origin: tuple[float, float, float] | None = None

    @model_validator(mode="wrap")
    @classmethod
    def _with_sections(cls, data, handler):
        """Validate the scene's own keys, then each section with its model; errors in pydantic's order.

        Errors come as pydantic lists them for fields: the scene's keys, then the sections, then
        the unknown keys; the dimension checks run only when all of them are valid.
        """
        if not isinstance(data, dict):
            return handler(data)
        own = {k: v for k, v in data.items() if k in cls.model_fields}
        errors: list[dict] = []
        scene = None
        try:
            scene = handler(own)
        except ValidationError as exc:
            errors += exc.errors()
        sections, unknown = {}, []
        for key, value in data.items():
            if key in cls.model_fields:
                continue
            section = SECTIONS.find(key) if isinstance(key, str) else None
            if section is None:
                unknown.append({"type": "extra_forbidden", "loc": (key,), "msg": "Extra inputs are not permitted",
                                "input": value})
                continue
            if value is None:  # a null section is an absent one, as with an optional field
                continue
            try:
                sections[key] = section.model.model_validate(value)
            except ValidationError as exc:
                errors += [dict(e, loc=(key, *e["loc"])) for e in exc.errors()]
        errors += unknown
        if errors:
            raise ValidationError.from_exception_data(cls.__name__, [_relocated(e) for e in errors])
        scene.__pydantic_extra__.update(sections)
        _check_dims(scene)
        return scene

    def section(self, name: str) -> BaseModel | None:
        """The validated value of scene section ``name``, or None if this scene has none."""
        return (self.__pydantic_extra__ or {}).get(name)

    @property
    def sections(self) -> dict[str, BaseModel]:
        """The scene's sections by name (see :mod:`wary.controller.formats.sections`)."""
        return dict(self.__pydantic_extra__ or {})

    @property
    def dim(self) -> int:
        return len(self.start)


# a section named like a field, a method or a property (``dim``, ``section``) would be shadowed by it
SCENE_KEYS.update(Scene.model_fields, (name for name in dir(Scene) if not name.startswith("_")))


def _relocated(error: dict) -> InitErrorDetails:
    """One of pydantic's error dicts as the details of a new ValidationError, with its type and message."""
    template = str(error["msg"]).replace("{", "{{").replace("}", "}}")  # the message is final, not a template
    return InitErrorDetails(type=PydanticCustomError(error["type"], template), loc=tuple(error["loc"]),
                            input=error.get("input"))


def _check_dims(scene: Scene) -> None:
    """Raise ValueError unless start, goal and obstacles agree on 2 or 3 coordinates and the sections accept it."""
    d = len(scene.start)
    if d not in (2, 3):
        raise ValueError(f"start: expected 2 or 3 coordinates, got {d}")
    for name, value in scene.sections.items():
        check = SECTIONS.get(name).check
        if check is not None:
            check(scene, value)
    if len(scene.goal) != d:
        raise ValueError(f"goal: expected {d} coordinates like start, got {len(scene.goal)}")
    for i, ob in enumerate(scene.obstacles):
        if ob.dim != d:
            raise ValueError(f"obstacles[{i}].position: expected {d} coordinates like start, got {ob.dim}")


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene YAML file; errors name the file and the field."""
    return load_model(Scene, path)


def obstacle_arrays(obstacles: tuple[ObstacleSpec, ...] | list[ObstacleSpec], dim: int) -> tuple[list[str], np.ndarray]:
    """Split obstacles into class names and an (n, dim) array of positions (m)."""
    names = [o.class_name for o in obstacles]
    pos = np.array([o.position for o in obstacles], dtype=float).reshape(len(names), dim)
    return names, pos


def check_scene_dim(scene: Scene, dim: int, *, file: str | Path | None = None) -> None:
    """Raise if a scene's dimension differs from the model's."""
    if scene.dim != dim:
        raise InputError(f"scene is {scene.dim}-D but the model is {dim}-D", file=file, field="start")
