"""Model hot-swap: what a tick builds from a model, and a model offered while running.

A :class:`ModelRuntime` is a model with everything the tick derives from it (task frame, iLQR
solver, weights, limits, obstacle tracker); installing a model builds a new one. A model offered
while running (a changed model directory, :mod:`.model_watch`) waits in :class:`ModelSwap` until
the controller may install it: at the next goal that arrives while no motion is in progress,
never mid-motion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from wary.controller.model.types import Model
from wary.controller.mpc.ilqr_solver import ILQRSolver
from wary.controller.obstacles.terms import HorizonObstacles, SceneObstacle
from wary.controller.problem.limits import Limits
from wary.controller.problem.weights import Weights
from wary.controller.service.frames import TaskFrame
from wary.controller.service.lag import fit_lag
from wary.controller.service.perception import ObstacleTracker
from wary.controller.service.settings import ServiceSettings
from wary.controller.service.trajectory import reference_at
from wary.obstacle_classes.catalogue import ClassCatalogue


@dataclass(frozen=True)
class ModelRuntime:
    """A model and what the tick builds from it (horizon in model steps of ``dt`` s)."""

    model: Model
    catalogue: ClassCatalogue
    frame: TaskFrame
    solver: ILQRSolver
    weights: Weights
    limits: Limits
    tracker: ObstacleTracker
    horizon: int

    @classmethod
    def build(cls, model: Model, catalogue: ClassCatalogue, settings: ServiceSettings) -> ModelRuntime:
        """Build the runtime of ``model`` and its class catalogue.

        ``settings.horizon`` and ``settings.max_iter`` override the model's, when given.
        """
        s = model.settings
        horizon = settings.horizon or s.horizon
        frame = TaskFrame(model.dim, np.array(settings.plane_origin, float))
        weights = s.weights(model.q)
        tracker = ObstacleTracker(catalogue, model.dim, horizon, frame=frame, vel=s.limits.vel, dt=s.dt, Q=weights.Q,
                                  max_obstacles=settings.max_obstacles)
        return cls(model, catalogue, frame, ILQRSolver(horizon, s.dt, settings.max_iter or s.max_iter, s.tol), weights,
                   s.limits, tracker, horizon)

    @property
    def dim(self) -> int:
        """The task's dimension, 2 or 3."""
        return self.model.dim

    @property
    def dt(self) -> float:
        """The model step, s."""
        return self.model.settings.dt

    def warm_up(self) -> None:
        """Compile and load every kernel a tick uses (numba, FCL bounds), so the first tick is on time."""
        d, H, dt = self.dim, self.horizon, self.dt
        start = np.asarray(self.model.skill.start, float)
        goal = np.asarray(self.model.skill.goal, float)
        nominal = self.model.skill.rollout(start, goal, max(self.model.duration, 2 * dt), dt)
        probe = HorizonObstacles([SceneObstacle(self.catalogue.default_name, 0.5 * (start + goal))],
                                 self.catalogue, d, H)
        probe.orient(nominal.x)
        rp, rv = reference_at(nominal.x, nominal.v, dt, 0.0, H)
        sol = self.solver.solve(np.concatenate([start, np.zeros(d)]), np.zeros((H, d)), rp, rv, self.weights,
                                self.limits, probe.build(rp))
        probe.check(sol.X[:, :d])
        probe.world.clearance(0, np.zeros(3), 0)
        t = np.arange(20) * dt
        fit_lag(t, np.zeros((20, d)), t + dt, np.zeros((20, d)), np.arange(0.0, 2 * dt, dt))


@dataclass(frozen=True)
class OfferedModel:
    """A model offered while running, its class catalogue, and what the node says about it (digest, ...)."""

    model: Model
    catalogue: ClassCatalogue
    info: dict | None


class ModelSwap:
    """Holds the latest model offered while running until the controller installs it."""

    def __init__(self):
        self._offered: OfferedModel | None = None

    def offer(self, model: Model, catalogue: ClassCatalogue, info: dict | None = None) -> None:
        """Offer ``model`` with ``catalogue`` and ``info``; a later offer replaces an earlier one."""
        self._offered = OfferedModel(model, catalogue, info)

    @property
    def pending(self) -> bool:
        """True while an offered model waits to be installed."""
        return self._offered is not None

    def take(self) -> OfferedModel:
        """The offered model, to install now (it is no longer pending)."""
        offered, self._offered = self._offered, None
        return offered
