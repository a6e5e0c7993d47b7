"""``wary plan``: run the learned closed-loop controller on the model dynamics for one scene.

The nominal skill is rolled out from the scene's start to its goal over its duration (the
model's demonstrated duration if the scene gives none); the MPC then follows it in closed loop
with one reward term per obstacle, each from the obstacle's class (the model's learned class,
else a built-in or plugin class, else the default class with a warning), for the nominal
duration plus a settling time. When every obstacle uses the centre feature (as learned classes
do) this is exactly the compiled loop that IOC fitted; otherwise features are linearised once
per step from the previous plan (shape-aware, :mod:`wary.controller.obstacles.terms`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from wary.controller.base.errors import InputError
from wary.controller.formats.scene import Scene
from wary.controller.model.types import Model
from wary.controller.mpc.closed_loop import Trajectory, run, run_static
from wary.controller.mpc.ilqr_solver import ILQRSolver
from wary.controller.mpc.receding import RecedingHorizon, reference_window
from wary.controller.obstacles.terms import HorizonObstacles, SceneObstacle
from wary.controller.problem.reward import KIND_QUADRATIC
from wary.controller.skill import Rollout
from wary.obstacle_classes.catalogue import ClassCatalogue, load_catalogue

SETTLE_TIME = 1.0  # s of closed loop after the nominal motion ends, to arrive and settle


@dataclass(frozen=True)
class Plan:
    """A planned path: the executed trajectory, the nominal it followed, and per-obstacle clearances (m)."""

    trajectory: Trajectory
    nominal: Rollout
    labels: tuple[str, ...]
    classes: tuple[str, ...]
    positions: np.ndarray
    clearances: np.ndarray

    @property
    def goal_error(self) -> float:
        return float(np.linalg.norm(self.trajectory.p[-1] - self.nominal.x[-1]))


def scene_obstacles(scene: Scene) -> list[SceneObstacle]:
    """The scene's obstacles as the controller sees them (label, position, optional size)."""
    return [SceneObstacle(o.class_name, np.array(o.position, float),
                          None if o.size is None else np.array(o.size, float)) for o in scene.obstacles]


def plan(model: Model, scene: Scene, catalogue: ClassCatalogue, *, scene_file: str | Path | None = None) -> Plan:
    """Plan ``scene`` with ``model``; obstacle classes come from ``catalogue``."""
    if scene.dim != model.dim:
        raise InputError(f"scene is {scene.dim}-D but the model is {model.dim}-D", file=scene_file, field="start")
    s = model.settings
    duration = scene.duration or model.duration
    dt = s.dt
    n_nominal = round(duration / dt)
    nominal = model.skill.rollout(np.array(scene.start), np.array(scene.goal), n_nominal * dt, dt)
    n_steps = n_nominal + round(SETTLE_TIME / dt)
    obstacles = scene_obstacles(scene)
    horizon = HorizonObstacles(obstacles, catalogue, model.dim, s.horizon)
    horizon.orient(nominal.x)
    s0 = np.concatenate([np.array(scene.start, float), np.zeros(model.dim)])
    weights = s.weights(model.q)
    static = all(f == "centre" for f in horizon.feature) and not np.any(horizon.kind == KIND_QUADRATIC)
    if static:
        traj = run_static(s0, nominal.x, nominal.v, n_steps, horizon=s.horizon, dt=dt, weights=weights,
                          limits=s.limits, kind=horizon.kind, weight=horizon.weight, precision=horizon.precision,
                          margin=horizon.margin, positions=horizon.centre_anchors(), max_iter=s.max_iter, tol=s.tol)
    else:
        controller = RecedingHorizon(ILQRSolver(s.horizon, dt, s.max_iter, s.tol), weights, s.limits)
        first, _ = reference_window(nominal.x, nominal.v, 0, s.horizon)
        traj = run(s0, nominal.x, nominal.v, n_steps, controller, horizon.obstacles_at(first))
    positions = np.array([o.position for o in obstacles], float).reshape(-1, model.dim)
    clear = np.array([np.min(np.linalg.norm(traj.p - p, axis=1)) for p in positions])
    return Plan(traj, nominal, tuple(o.label for o in obstacles), tuple(e.name for e in horizon.entries),
                positions, clear)


def catalogue_for(model_dir: str | Path) -> ClassCatalogue:
    """The class catalogue a model plans with: built-ins, plugins, then the model's classes."""
    return load_catalogue(model_dir)
