"""Scenes: obstacles (class name + position), start, goal and timing, as read from scene YAML."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator
from wary.controller.base.errors import InputError
from wary.controller.base.validation import load_model
from wary.controller.tasks.sweep.scene import SweepSetup


class ObstacleSpec(BaseModel):
    """One obstacle in a scene or a demonstration.

    ``class`` is any name; ``position`` is in metres, same dimension as the trajectory.
    ``size`` (optional, metres) is the detected bounding-box extent, used by classes whose
    geometry scales with the detection.
    """

    model_config = ConfigDict(extra="forbid", populate_by_name=True, frozen=True)

    class_name: str = Field(alias="class", min_length=1)
    position: tuple[float, ...]
    size: tuple[float, ...] | None = None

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
        return out


class Scene(BaseModel):
    """A planning problem: where to start, where to go, and what is in the way.

    ``duration`` (s) defaults to the learned skill's demonstrated duration; ``dt`` (s) to the
    controller's step. ``walls`` are polylines drawn in plots and built as bodies by the simulator;
    ``plane_origin`` places a planar (2-D) scene in the arm's 3-D base frame. ``sweep`` (planar
    scenes only) adds the sweeping task's brush, dust pan and loose objects
    (:mod:`wary.controller.tasks.sweep.scene`).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    start: tuple[float, ...]
    goal: tuple[float, ...]
    obstacles: tuple[ObstacleSpec, ...] = ()
    duration: float | None = Field(default=None, gt=0)
    dt: float | None = Field(default=None, gt=0)
    frame: str | None = None
    walls: tuple[tuple[tuple[float, float], ...], ...] = ()
    plane_origin: tuple[float, float, float] | None = None
    sweep: SweepSetup | None = None

    @model_validator(mode="after")
    def _dims(self) -> Scene:
        d = len(self.start)
        if d not in (2, 3):
            raise ValueError(f"start: expected 2 or 3 coordinates, got {d}")
        if self.sweep is not None and d != 2:
            raise ValueError(f"sweep: the sweeping task is planar, but start has {d} coordinates")
        if len(self.goal) != d:
            raise ValueError(f"goal: expected {d} coordinates like start, got {len(self.goal)}")
        for i, ob in enumerate(self.obstacles):
            if ob.dim != d:
                raise ValueError(f"obstacles[{i}].position: expected {d} coordinates like start, got {ob.dim}")
        return self

    @property
    def dim(self) -> int:
        return len(self.start)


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
