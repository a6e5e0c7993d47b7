"""Perceived obstacles -> the MPC's obstacle terms, kept current from tick to tick.

A ``scene/obstacles`` message (vision_msgs/Detection3DArray, 3-D in ``PSM1_base``) becomes a list
of :class:`~wary.controller.obstacles.terms.SceneObstacle` in task coordinates: a planar task takes
each detection's projection onto its plane (an obstacle above or below the plane still counts,
conservatively). Each label is resolved in the class catalogue (an unknown label gets the default
class, logged once). :class:`ObstacleTracker` keeps one
:class:`~wary.controller.obstacles.terms.HorizonObstacles`:

* the same labels and sizes in the same order, positions changed: obstacles are *moved* (no FCL
  rebuild) and the path-frame terms re-oriented;
* anything else (an obstacle appears or disappears, a label changes): rebuilt;
* nothing changed (the simulator republishes at 10 Hz): nothing to do.

When every term is a compiled Gaussian on the centre feature (learned classes are) the solver's
:class:`~wary.controller.problem.obstacle_set.ObstacleSet` does not depend on the plan and is cached;
otherwise it is linearised each tick at the previous plan's positions.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from wary.controller.geometry.collision import HorizonCheck
from wary.controller.obstacles.terms import HorizonObstacles, SceneObstacle
from wary.controller.problem.obstacle_set import ObstacleSet
from wary.controller.problem.reward import KIND_QUADRATIC
from wary.controller.service.frames import TaskFrame
from wary.controller.wire.codec import Detection

MOVE_EPS = 1e-7  # m: smaller position changes are "unchanged"


@dataclass(frozen=True)
class TrackedObstacle:
    """One obstacle as the controller uses it: id, label, resolved class, task position (d,) m."""

    key: str
    label: str
    cls: str
    position: np.ndarray
    size: np.ndarray | None


def detections_to_obstacles(detections: Sequence[Detection], frame: TaskFrame) -> list[SceneObstacle]:
    """Detections (3-D, ``PSM1_base``) -> obstacles in task coordinates; an all-zero size means none."""
    out = []
    for d in detections:
        size = np.array(d.size, float)
        out.append(SceneObstacle(d.class_id, frame.to_task(d.position), size if np.any(size > 0) else None))
    return out


def obstacle_keys(detections: Sequence[Detection]) -> list[str]:
    """A stable key per detection: its tracking id, else ``label#index``."""
    return [d.id or f"{d.class_id}#{i}" for i, d in enumerate(detections)]


class ObstacleTracker:
    """The current obstacles and their MPC terms.

    Parameters
    ----------
    catalogue: the class catalogue (built-ins, plugins, the model's learned classes).
    dim: the task dimension. horizon: H.
    """

    def __init__(self, catalogue, dim: int, horizon: int):
        self.catalogue = catalogue
        self.dim = dim
        self.horizon = horizon
        self.terms = HorizonObstacles([], catalogue, dim, horizon)
        self.keys: list[str] = []
        self._nominal: np.ndarray | None = None
        self._cached: ObstacleSet | None = None
        self.rebuilds = 0
        self.moves = 0

    @property
    def count(self) -> int:
        return self.terms.count

    @property
    def static(self) -> bool:
        """True when the solver's terms do not depend on the plan (centre features, compiled kernels)."""
        t = self.terms
        return all(f == "centre" for f in t.feature) and not np.any(t.kind == KIND_QUADRATIC)

    def obstacles(self) -> list[TrackedObstacle]:
        t = self.terms
        return [TrackedObstacle(k, o.label, e.name, np.array(o.position), o.size)
                for k, o, e in zip(self.keys, t.obstacles, t.entries, strict=True)]

    def positions(self) -> np.ndarray:
        """(n, d) obstacle positions, m."""
        return np.array([o.position for o in self.terms.obstacles], float).reshape(self.count, self.dim)

    def update(self, obstacles: Sequence[SceneObstacle], keys: Sequence[str]) -> str:
        """Take a new perception; returns "unchanged", "moved" or "rebuilt"."""
        old = self.terms.obstacles
        same_set = (len(old) == len(obstacles) and list(keys) == self.keys and all(
            a.label == b.label and _same_size(a.size, b.size) for a, b in zip(old, obstacles, strict=True)))
        if same_set:
            moved = [i for i, (a, b) in enumerate(zip(old, obstacles, strict=True))
                     if np.max(np.abs(np.asarray(a.position) - b.position)) > MOVE_EPS]
            if not moved:
                return "unchanged"
            for i in moved:
                self.terms.move(i, obstacles[i].position)
            self.moves += 1
            result = "moved"
        else:
            self.terms = HorizonObstacles(list(obstacles), self.catalogue, self.dim, self.horizon)
            self.keys = list(keys)
            self.rebuilds += 1
            result = "rebuilt"
        if self._nominal is not None:
            self.terms.orient(self._nominal)
        self._cached = None
        return result

    def orient(self, nominal: np.ndarray) -> None:
        """Orient path-frame terms along a new nominal path (K+1, d), m."""
        self._nominal = np.asarray(nominal, float)
        self.terms.orient(self._nominal)
        self._cached = None

    def obstacle_set(self, predicted: np.ndarray) -> ObstacleSet:
        """The solver's terms for this tick, linearised at predicted positions (H+1, d) when needed."""
        if self.count == 0:
            if self._cached is None:
                self._cached = ObstacleSet.empty(self.horizon + 1, self.dim)
            return self._cached
        if self.static:
            if self._cached is None:
                self._cached = self.terms.build(predicted)
            return self._cached
        return self.terms.build(predicted)

    def check(self, positions: np.ndarray) -> HorizonCheck:
        """FCL check of planned positions (m, d): tool tip (and shaft in 3-D) against inflated geometry."""
        return self.terms.check(positions)

    def clearances(self, position: np.ndarray) -> np.ndarray:
        """Exact FCL clearance (n,) m of the tool tip at ``position`` (d,) from each inflated geometry."""
        from wary.controller.geometry.shapes import embed

        p = embed(np.asarray(position, float))
        world = self.terms.world
        return np.array([world.clearance(0, p, o) for o in range(self.count)], float)


def _same_size(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return bool(np.allclose(a, b, atol=1e-9))
