"""What is in progress: a goal whose nominal rolls out, the motion toward it, the setpoint stream.

The :class:`~.states.StateMachine` holds them; the tick pipeline (:mod:`.pipeline`) advances them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from wary.controller.obstacles.claims import GoalClaim
from wary.controller.service.estimator import StateEstimator
from wary.controller.service.limiter import SetpointLimiter
from wary.controller.service.perception import ObstacleTracker
from wary.controller.skill import Rollout


@dataclass(frozen=True)
class PendingGoal:
    """An accepted goal whose nominal rollout is being computed (task coordinates, m; times s)."""

    key: int
    goal: np.ndarray
    goal_base: np.ndarray
    start: np.ndarray
    duration: float
    accepted_at: float
    orientation: np.ndarray


@dataclass
class Motion:
    """The motion toward the current goal (task coordinates, m; times s).

    ``fade`` (K+1,): the arrival fade of the nominal's obstacle terms
    (:func:`wary.controller.problem.arrival.obstacle_fade`); ``claims``: the obstacles whose reach
    covers the goal when the motion started (:mod:`wary.controller.obstacles.claims`).
    """

    goal: np.ndarray
    goal_base: np.ndarray
    start: np.ndarray
    nominal: Rollout
    duration: float
    accepted_at: float
    orientation: np.ndarray
    progress: float = 0.0
    paused: str = ""
    rest_since: float | None = None
    min_distance: dict[str, float] = field(default_factory=dict)
    fade: np.ndarray | None = None
    claims: tuple[GoalClaim, ...] = ()

    def note_distances(self, tracker: ObstacleTracker, m: np.ndarray) -> None:
        """Keep each tracked obstacle's smallest distance (m) from the measured tool position ``m`` (d,) m."""
        if tracker.count == 0:
            return
        dist = np.linalg.norm(tracker.positions() - m, axis=1)
        for key, dd in zip(tracker.keys, dist, strict=True):
            old = self.min_distance.get(key)
            if old is None or dd < old:
                self.min_distance[key] = float(dd)


@dataclass
class Stream:
    """What lives while setpoints stream without a break: the estimator, the clamp, the last plan.

    ``s0`` (2d,) the plan's start state (m, m/s); ``U`` (H, d) m/s^2 and ``X`` (H+1, 2d) the plan;
    ``t_plan`` s when it was solved, ``t_last`` s the last tick; ``z`` m a planar setpoint's height;
    ``over_since`` s: the arrival of the first measurement of the current run beyond the tracking-error
    budget (None: the last one was within it).
    """

    estimator: StateEstimator
    limiter: SetpointLimiter
    s0: np.ndarray
    U: np.ndarray
    X: np.ndarray
    t_plan: float
    t_last: float
    z: float
    over_since: float | None = None
